lightloc_add_test(lightloc_model_tests
  SOURCES heads_test.cpp encoder_test.cpp encoder_backward_test.cpp
  LIBS lightloc_model
  GPU)
# Frame preprocessing, ground truth and the one-file model.
lightloc_add_test(lightloc_model_io_tests
  SOURCES frame_input_test.cpp lightloc_model_test.cpp hierarchical_head_test.cpp scene_memory_test.cpp scene_map_test.cpp memory_search_test.cpp
  LIBS lightloc_model
  GPU)
