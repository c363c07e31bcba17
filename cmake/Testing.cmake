# Test registration. Every test carries labels (docs/testing.md, "Labels"), set here so that a new
# test gets them by construction:
#   gpu   needs a Vulkan device (lavapipe counts): validation layer on, single-threaded lavapipe
#   cpu   no Vulkan at all: the loader is pointed at a driver file that does not exist, so a cpu
#         test that opens a device fails instead of quietly becoming a GPU test
#   e2e   the CLI or a script end to end (tests/tools, the converter's Python checks)
#   slow  over about 20 s on the 2-core CI machine (listed by hand: SLOW below, lightloc_label_tests)
# `ctest -L cpu` is the quick subset (under a minute), `ctest -LE slow` the suite without the long
# training tests.
include(GoogleTest)
find_package(GTest REQUIRED)

# The test files' own code (setup, comparisons) at -O1: it compiles in 60-70 % of the time -O3 takes
# (docs/building.md), and what the tests spend their time in, the library and its CPU references,
# keeps the build type's flags. Empty: the build type's flags for the tests too.
set(LIGHTLOC_TEST_OPTIMIZATION -O1 CACHE STRING "Optimisation flag of the test sources (empty: the build type's)")
function(lightloc_test_optimization target)
  if(LIGHTLOC_TEST_OPTIMIZATION)
    target_compile_options(${target} PRIVATE ${LIGHTLOC_TEST_OPTIMIZATION})
  endif()
endfunction()

# What a cpu test sees instead of the system's Vulkan drivers (the old and the new loader variable).
set(LIGHTLOC_NO_VULKAN_DRIVER /nonexistent/lightloc-cpu-test-has-no-vulkan.json)

# lightloc_add_test(<name> SOURCES a.cpp b.cpp LIBS lightloc_<part> [GPU] [SLOW Suite.Test ...])
# Builds one GoogleTest executable linked against the layers it tests (LIBS) and registers every
# TEST as its own ctest test, so that `ctest -j2` spreads them over both cores. GPU tests (those
# that create a Vulkan context) run with the Khronos validation layer on (LIGHTLOC_VALIDATION=1)
# and a single-threaded lavapipe (LP_NUM_THREADS=1, two test processes use the two cores); any
# validation message fails the test. The others are labelled cpu and see no Vulkan driver. SLOW
# names the TESTs of this executable that also get the label slow.
function(lightloc_add_test name)
  cmake_parse_arguments(T "GPU" "" "SOURCES;LIBS;SLOW" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  lightloc_test_optimization(${name})
  target_link_libraries(${name} PRIVATE ${T_LIBS} lightloc_test_support GTest::gtest GTest::gmock)
  # One value per property: gtest_discover_tests flattens a list value into separate arguments
  # (an ENVIRONMENT of two variables lost the second one and the TIMEOUT after it).
  if(T_GPU)
    target_link_libraries(${name} PRIVATE lightloc_gpu_test_support)
    set(kind gpu)
    set(props ENVIRONMENT LIGHTLOC_VALIDATION=1 ENVIRONMENT_MODIFICATION LP_NUM_THREADS=set:1)
  else()
    set(kind cpu)
    set_property(GLOBAL APPEND PROPERTY LIGHTLOC_CPU_TEST_TARGETS ${name})
    set(props ENVIRONMENT VK_ICD_FILENAMES=${LIGHTLOC_NO_VULKAN_DRIVER}
              ENVIRONMENT_MODIFICATION VK_DRIVER_FILES=set:${LIGHTLOC_NO_VULKAN_DRIVER})
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ${props} LABELS ${kind} TIMEOUT 600)
  if(T_SLOW)
    # The discovered tests exist only when ctest reads the list written after the build, so the
    # slow label is set by a file ctest reads after that list (same directory, appended later).
    set(slow_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_slow_labels.cmake)
    set(body "# Written by cmake/Testing.cmake: the slow TESTs of ${name}.\n")
    foreach(t ${T_SLOW})
      string(APPEND body "set_tests_properties([==[${t}]==] PROPERTIES LABELS \"${kind};slow\")\n")
    endforeach()
    file(WRITE ${slow_file} "${body}")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${slow_file})
  endif()
endfunction()

# lightloc_label_tests(<cpu|gpu> [E2E] [SLOW] TESTS <test>...): the labels of tests added with
# add_test (the CLI, scripts, gtest filters). A cpu test also gets the missing Vulkan driver; the
# environment of a gpu test is its own (ENVIRONMENT), as those tests set different lavapipe knobs.
function(lightloc_label_tests kind)
  cmake_parse_arguments(L "E2E;SLOW" "" "TESTS" ${ARGN})
  if(NOT kind MATCHES "^(cpu|gpu)$")
    message(FATAL_ERROR "lightloc_label_tests: the first argument is cpu or gpu, not '${kind}'")
  endif()
  set(labels ${kind})
  if(L_E2E)
    list(APPEND labels e2e)
  endif()
  if(L_SLOW)
    list(APPEND labels slow)
  endif()
  set_tests_properties(${L_TESTS} PROPERTIES LABELS "${labels}")
  if(kind STREQUAL "cpu")
    set_tests_properties(${L_TESTS} PROPERTIES ENVIRONMENT_MODIFICATION
      "VK_ICD_FILENAMES=set:${LIGHTLOC_NO_VULKAN_DRIVER};VK_DRIVER_FILES=set:${LIGHTLOC_NO_VULKAN_DRIVER}")
  endif()
endfunction()

# lightloc_cpu_test_target(<target>...): marks executables that tests labelled cpu run (the CLI,
# the fuzz replays), so the target `cpu_tests` builds them (lightloc_add_test marks its own).
function(lightloc_cpu_test_target)
  set_property(GLOBAL APPEND PROPERTY LIGHTLOC_CPU_TEST_TARGETS ${ARGN})
endfunction()

# The target `cpu_tests`: every executable `ctest -L cpu` needs and nothing else, so that a
# sanitizer build can skip the GPU tests' executables (`make test SANITIZE=...`). Called once, last.
function(lightloc_add_cpu_tests_target)
  get_property(targets GLOBAL PROPERTY LIGHTLOC_CPU_TEST_TARGETS)
  list(REMOVE_DUPLICATES targets)
  add_custom_target(cpu_tests DEPENDS ${targets})
endfunction()

# A test of the labels themselves (label cpu): `ctest -N -LE "^(cpu|gpu)$"` lists the tests that carry
# neither label, and there must be none. It runs after the build, so it sees the discovered
# GoogleTest tests too; an executable left unbuilt (cpu_tests builds only some) shows as one
# unlabelled <target>_NOT_BUILT test, which is not counted. Called once, from tests/CMakeLists.txt.
function(lightloc_add_label_check)
  add_test(NAME ctest.every_test_is_cpu_or_gpu
    COMMAND ${CMAKE_CTEST_COMMAND} -N -LE "^(cpu|gpu)$" -E "_NOT_BUILT$"
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(ctest.every_test_is_cpu_or_gpu PROPERTIES PASS_REGULAR_EXPRESSION "Total Tests: 0\n")
  lightloc_label_tests(cpu TESTS ctest.every_test_is_cpu_or_gpu)
endfunction()

# lightloc_add_mpi_test(<name> SOURCES ... LIBS ... RANKS <n>... [FILTER_<n> <gtest filter>]):
# one GoogleTest executable (tests/support/mpi_test_main.cpp) registered once per rank count as
# `<name>.np<n>`, run as `mpirun -np <n>` with every rank pinned to its own core where the machine
# has a core per rank (else oversubscribed). Labels gpu and mpi: each rank opens its own lavapipe
# device under the validation layer; with CPU, cpu and mpi (no Vulkan driver). Nothing is
# registered in a build without MPI.
function(lightloc_add_mpi_test name)
  cmake_parse_arguments(T "CPU" "" "SOURCES;LIBS;RANKS;FILTER_2;FILTER_3" ${ARGN})
  if(NOT LIGHTLOC_HAVE_MPI)
    return()
  endif()
  add_executable(${name} ${PROJECT_SOURCE_DIR}/tests/support/mpi_test_main.cpp ${T_SOURCES})
  lightloc_test_optimization(${name})
  target_link_libraries(${name} PRIVATE ${T_LIBS} lightloc_parallel lightloc_test_support GTest::gtest GTest::gmock)
  if(NOT T_CPU)
    target_link_libraries(${name} PRIVATE lightloc_gpu_test_support)
  else()
    set_property(GLOBAL APPEND PROPERTY LIGHTLOC_CPU_TEST_TARGETS ${name})
  endif()
  cmake_host_system_information(RESULT cores QUERY NUMBER_OF_PHYSICAL_CORES)
  foreach(n ${T_RANKS})
    if(n GREATER cores)
      set(placement --oversubscribe --bind-to none)
    else()
      set(placement --bind-to core --map-by core)
    endif()
    set(filter)
    if(T_FILTER_${n})
      set(filter --gtest_filter=${T_FILTER_${n}})
    endif()
    add_test(NAME ${name}.np${n}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${n} ${placement} $<TARGET_FILE:${name}> ${filter}
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    # Open MPI refuses root unless both variables are set (CI containers run as root).
    # No single-copy (CMA) transfers: containers often forbid the ptrace they need.
    set(env "LIGHTLOC_TEST_RANKS=${n};OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_btl_vader_single_copy_mechanism=none")
    if(T_CPU)
      set(labels "cpu;mpi")
      list(APPEND env "VK_ICD_FILENAMES=${LIGHTLOC_NO_VULKAN_DRIVER}" "VK_DRIVER_FILES=${LIGHTLOC_NO_VULKAN_DRIVER}")
    else()
      set(labels "gpu;mpi")
      list(APPEND env LIGHTLOC_VALIDATION=1 LP_NUM_THREADS=1)
    endif()
    set_tests_properties(${name}.np${n} PROPERTIES LABELS "${labels}" PROCESSORS ${n} TIMEOUT 900 ENVIRONMENT "${env}")
  endforeach()
endfunction()
