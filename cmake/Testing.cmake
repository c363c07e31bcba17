# lightloc_add_test(<name> SOURCES a.cpp b.cpp [GPU])
# Builds one GoogleTest executable and registers every TEST as its own ctest test so that
# `ctest -j2` spreads them over both cores. GPU tests (those that create a Vulkan context) run
# with the Khronos validation layer on (LIGHTLOC_VALIDATION=1) and a single-threaded lavapipe,
# so that two test processes use the two cores; any validation message fails the test.
include(GoogleTest)
find_package(GTest REQUIRED)

function(lightloc_add_test name)
  cmake_parse_arguments(T "GPU" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE lightloc lightloc_test_support GTest::gtest GTest::gmock ${T_LIBS})
  set(props "")
  if(T_GPU)
    set(props ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1")
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ${props} TIMEOUT 600)
endfunction()
