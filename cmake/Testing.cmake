# lightloc_add_test(<name> SOURCES a.cpp b.cpp LIBS lightloc_<part> [GPU])
# Builds one GoogleTest executable linked against the layers it tests (LIBS) and registers every
# TEST as its own ctest test, so that `ctest -j2` spreads them over both cores. GPU tests (those
# that create a Vulkan context) run with the Khronos validation layer on (LIGHTLOC_VALIDATION=1)
# and a single-threaded lavapipe (LP_NUM_THREADS=1, two test processes use the two cores); any
# validation message fails the test.
include(GoogleTest)
find_package(GTest REQUIRED)

function(lightloc_add_test name)
  cmake_parse_arguments(T "GPU" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} lightloc_test_support GTest::gtest GTest::gmock)
  set(props "")
  if(T_GPU)
    target_link_libraries(${name} PRIVATE lightloc_gpu_test_support)
    set(props ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1")
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ${props} TIMEOUT 600)
endfunction()
