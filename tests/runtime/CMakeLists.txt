lightloc_add_test(lightloc_runtime_test
  SOURCES context_test.cpp allocator_test.cpp
  LIBS lightloc_ops
  GPU)
