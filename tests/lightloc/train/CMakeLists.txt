lightloc_add_test(lightloc_train_tests
  SOURCES kmeans_test.cpp rsd_test.cpp
  LIBS lightloc_train)
# The fused regression-head step runs shaders: its own executable under the GPU test settings.
lightloc_add_test(lightloc_train_gpu_tests
  SOURCES scr_step_test.cpp
  LIBS lightloc_train lightloc_model
  GPU)
