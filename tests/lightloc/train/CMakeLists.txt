lightloc_add_test(lightloc_train_tests
  SOURCES kmeans_test.cpp rsd_test.cpp descriptor_probe_test.cpp frame_screening_test.cpp frame_prefetch_test.cpp
  LIBS lightloc_train)
# The fused regression-head step runs shaders: its own executable under the GPU test settings.
lightloc_add_test(lightloc_train_gpu_tests
  SOURCES scr_step_test.cpp
  LIBS lightloc_train lightloc_model
  GPU)
# Backbone pre-training (trainable encoder + one head per scene) on tiny synthetic scenes.
lightloc_add_test(lightloc_backbone_tests
  SOURCES backbone_trainer_test.cpp
  LIBS lightloc_train lightloc_model lightloc_backbone_test_scene
  GPU)
# Training pipeline: the chunked row store and end-to-end scene training on a tiny simulated street.
lightloc_add_test(lightloc_scene_training_tests
  SOURCES row_store_test.cpp scene_training_test.cpp scene_training_phases_test.cpp
  LIBS lightloc_train lightloc_sim lightloc_sim_test_scene
  GPU)
# A model that localizes: the scene memory trained on a small simulated street (<= 120 s).
lightloc_add_test(lightloc_scene_memory_tests
  SOURCES scene_memory_training_test.cpp
  LIBS lightloc_train lightloc_sim lightloc_localize lightloc_sim_test_scene
  GPU
  SLOW SceneMemoryTrainingTest.LocalizesThreeTimesBetterThanTheClassCentreAndFailsWithoutDescriptors)
# Pre-training and SCR split over an MPI job against one process (labels gpu and mpi): under
# mpirun -np 2 every test, under -np 3 the bit-identical ones.
lightloc_add_mpi_test(lightloc_training_mpi_tests
  SOURCES training_mpi_test.cpp
  LIBS lightloc_train lightloc_sim lightloc_sim_test_scene lightloc_backbone_test_scene
  RANKS 2 3
  FILTER_3 *Deterministic*:*Resume*)
