# lightloc_model: the LightLoc prediction heads (classifier and regressor) built from ops/ modules.
add_library(lightloc_model STATIC classifier_head.cpp hierarchical_head.cpp regressor_head.cpp encoder.cpp frame_input.cpp
  lightloc_model.cpp model_file_checks.cpp scene_memory.cpp scene_map.cpp memory_search.cpp)
target_link_libraries(lightloc_model PUBLIC lightloc_nn lightloc_ops lightloc_sparse lightloc_headers)
target_link_libraries(lightloc INTERFACE lightloc_model)
