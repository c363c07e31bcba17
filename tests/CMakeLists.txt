# Shared test support: main() and small CPU helpers (temporary directories, shared-data path).
add_library(lightloc_test_support STATIC support/test_main.cpp support/test_paths.cpp support/finite_difference.cpp)
target_link_libraries(lightloc_test_support PUBLIC lightloc_headers GTest::gtest)
target_compile_definitions(lightloc_test_support PUBLIC LIGHTLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Not a unity build: main() must stay an object of its own, which the linker takes from the archive
# only when the executable has none (the mpi tests bring their own, support/mpi_test_main.cpp).
set_target_properties(lightloc_test_support PROPERTIES UNITY_BUILD OFF)
# GPU test support (the Vulkan context fixture that fails a test on validation messages).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/support/gpu_test.cpp)
  add_library(lightloc_gpu_test_support STATIC support/gpu_test.cpp support/host_device.cpp)
  target_link_libraries(lightloc_gpu_test_support PUBLIC lightloc_ops lightloc_test_support)
endif()

# Scene builders several test executables share, compiled once (docs/building.md): the small simulated
# street (tests/lightloc/sim) and the synthetic scenes of backbone pre-training (tests/lightloc/train).
if(TARGET lightloc_sim)
  add_library(lightloc_sim_test_scene STATIC lightloc/sim/sim_test_scene.cpp)
  target_link_libraries(lightloc_sim_test_scene PUBLIC lightloc_sim)
endif()
if(TARGET lightloc_train)
  add_library(lightloc_backbone_test_scene STATIC lightloc/train/synthetic_backbone_scene.cpp)
  target_link_libraries(lightloc_backbone_test_scene PUBLIC lightloc_train lightloc_model)
endif()

# tests/ mirrors the source tree; each folder with a CMakeLists.txt builds one test executable.
set(LIGHTLOC_TEST_DIRS "base;runtime;ops;ops/sparse;lightloc/data;lightloc/sim;lightloc/parallel;lightloc/model;lightloc/train;lightloc/localize;lightloc/slam;tools"
    CACHE STRING "test folders to build")
# A build folder configured before the simulator moved out of data/ (session 11) keeps the old path.
list(TRANSFORM LIGHTLOC_TEST_DIRS REPLACE "^lightloc/data/sim$" "lightloc/sim")
foreach(dir ${LIGHTLOC_TEST_DIRS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# Fuzz targets of the readers: replayed on their corpora here, fuzzed by `make fuzz` (LIGHTLOC_FUZZ).
add_subdirectory(fuzz)
# Every test is cpu or gpu (cmake/Testing.cmake); this test fails when one is neither.
lightloc_add_label_check()
# What `ctest -L cpu` runs besides the cpu GoogleTest executables: the CLI (tests/tools) and the replays.
if(TARGET lightloc_cli)
  lightloc_cpu_test_target(lightloc_cli)
endif()
lightloc_add_cpu_tests_target()
