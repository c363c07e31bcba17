lightloc_add_test(lightloc_model_tests
  SOURCES heads_test.cpp encoder_test.cpp
  LIBS lightloc_model
  GPU)
