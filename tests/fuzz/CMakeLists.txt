# libFuzzer targets for the readers of untrusted files (docs/testing.md, "Fuzzing"): one
# <name>_fuzz.cpp per reader family, its seed corpus in <name>/corpus and the inputs of past findings
# in <name>/crashers. With LIGHTLOC_FUZZ (clang) each links libFuzzer (`make fuzz` runs them);
# in the normal build each links fuzz_replay.cpp instead and ctest replays both folders (label cpu).
add_library(lightloc_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(lightloc_fuzz_support PUBLIC lightloc_data)

# lightloc_add_fuzz_target(<name> LIBS ...): <name>_fuzz (fuzz build) or <name>_fuzz_replay + its test.
function(lightloc_add_fuzz_target name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  if(LIGHTLOC_FUZZ)
    set(exe ${name}_fuzz)
    add_executable(${exe} ${name}_fuzz.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe ${name}_fuzz_replay)
    add_executable(${exe} ${name}_fuzz.cpp fuzz_replay.cpp)
    add_test(NAME fuzz_replay.${name}
             COMMAND ${exe} ${CMAKE_CURRENT_SOURCE_DIR}/${name}/corpus ${CMAKE_CURRENT_SOURCE_DIR}/${name}/crashers)
    set_tests_properties(fuzz_replay.${name} PROPERTIES LABELS cpu TIMEOUT 120)
  endif()
  target_link_libraries(${exe} PRIVATE lightloc_fuzz_support ${F_LIBS})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endfunction()

lightloc_add_fuzz_target(manifest LIBS lightloc_data)
lightloc_add_fuzz_target(scan LIBS lightloc_data)
lightloc_add_fuzz_target(pcd LIBS lightloc_data)
lightloc_add_fuzz_target(ply LIBS lightloc_data)
lightloc_add_fuzz_target(pose LIBS lightloc_data)
lightloc_add_fuzz_target(h5_poses LIBS lightloc_data)
lightloc_add_fuzz_target(tensor_file LIBS lightloc_model)
