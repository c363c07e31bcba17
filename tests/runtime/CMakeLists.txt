# The memory-type choice and the kernel profile on devices not at hand: pure functions, no device.
lightloc_add_test(lightloc_runtime_cpu_test
  SOURCES memory_types_test.cpp memory_budget_test.cpp kernel_profile_test.cpp lavapipe_width_test.cpp host_pages_test.cpp
  LIBS lightloc_runtime)
lightloc_add_test(lightloc_runtime_test
  SOURCES context_test.cpp allocator_test.cpp stream_lifetime_test.cpp submit_count_test.cpp indirect_dispatch_test.cpp
  LIBS lightloc_ops
  GPU)
# The runtime tests again with the layer's synchronization validation (docs/environment.md,
# LIGHTLOC_SYNC_VALIDATION): it must stay silent, and it must see a deliberate hazard.
add_test(NAME runtime.sync_validation
  COMMAND lightloc_runtime_test
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(runtime.sync_validation PROPERTIES
  ENVIRONMENT "LIGHTLOC_SYNC_VALIDATION=1;LP_NUM_THREADS=1"
  TIMEOUT 600)
lightloc_label_tests(gpu TESTS runtime.sync_validation)
