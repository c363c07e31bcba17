# libFuzzer targets for the readers of untrusted files (docs/testing.md, "Fuzzing"): one
# <name>_fuzz.cpp per reader family, its seed corpus in <name>/corpus and the inputs of past findings
# in <name>/crashers. With LIGHTLOC_FUZZ (clang) each links libFuzzer (`make fuzz` runs them);
# in the normal build each links fuzz_replay.cpp instead and ctest replays both folders (label cpu).
add_library(lightloc_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(lightloc_fuzz_support PUBLIC lightloc_data)
if(NOT LIGHTLOC_FUZZ)
  # The replay main() every <name>_fuzz_replay links, compiled once.
  add_library(lightloc_fuzz_replay_main STATIC fuzz_replay.cpp)
endif()

# lightloc_add_fuzz_target(<name> LIBS ... [REPLAY_ONLY <folder>]): <name>_fuzz (fuzz build) or
# <name>_fuzz_replay + its test. REPLAY_ONLY names a folder of <name>/ replayed by ctest but not
# given to libFuzzer: inputs that crash a library the target calls in-process, which the replayed
# (public) reader survives (h5_poses: libhdf5 run in a child process).
function(lightloc_add_fuzz_target name)
  cmake_parse_arguments(F "" "REPLAY_ONLY" "LIBS" ${ARGN})
  if(LIGHTLOC_FUZZ)
    set(exe ${name}_fuzz)
    add_executable(${exe} ${name}_fuzz.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe ${name}_fuzz_replay)
    add_executable(${exe} ${name}_fuzz.cpp)
    target_link_libraries(${exe} PRIVATE lightloc_fuzz_replay_main)
    target_compile_definitions(${exe} PRIVATE LIGHTLOC_FUZZ_REPLAY=1)
    set(folders ${CMAKE_CURRENT_SOURCE_DIR}/${name}/corpus ${CMAKE_CURRENT_SOURCE_DIR}/${name}/crashers)
    if(F_REPLAY_ONLY)
      list(APPEND folders ${CMAKE_CURRENT_SOURCE_DIR}/${name}/${F_REPLAY_ONLY})
    endif()
    add_test(NAME fuzz_replay.${name} COMMAND ${exe} ${folders})
    set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 120)
    lightloc_label_tests(cpu TESTS fuzz_replay.${name})
    lightloc_cpu_test_target(${exe})
  endif()
  target_link_libraries(${exe} PRIVATE lightloc_fuzz_support ${F_LIBS})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endfunction()

lightloc_add_fuzz_target(manifest LIBS lightloc_data)
lightloc_add_fuzz_target(scan LIBS lightloc_data)
lightloc_add_fuzz_target(pcd LIBS lightloc_data)
lightloc_add_fuzz_target(ply LIBS lightloc_data)
lightloc_add_fuzz_target(pose LIBS lightloc_data)
lightloc_add_fuzz_target(h5_poses LIBS lightloc_data REPLAY_ONLY libhdf5-crashes)
lightloc_add_fuzz_target(tensor_file LIBS lightloc_model)
