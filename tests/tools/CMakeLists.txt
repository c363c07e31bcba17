# The released-checkpoint converter (tools/convert_checkpoint.py); needs no CLI.
add_subdirectory(converter)

# End-to-end checks of the `lightloc` CLI: exit codes and messages a user sees.
if(NOT TARGET lightloc_cli)
  return()
endif()
set(cli $<TARGET_FILE:lightloc_cli>)
set(tmp ${CMAKE_CURRENT_BINARY_DIR})
file(WRITE ${tmp}/bad_manifest.json "{\"name\": \"x\", \"train\": [{\"path\": \"nowhere\"}]}")

add_test(NAME cli.devices_lists_lavapipe COMMAND ${cli} devices)
set_tests_properties(cli.devices_lists_lavapipe PROPERTIES PASS_REGULAR_EXPRESSION "llvmpipe.*\n.*type cpu")

add_test(NAME cli.help_lists_commands COMMAND ${cli} --help)
set_tests_properties(cli.help_lists_commands PROPERTIES PASS_REGULAR_EXPRESSION "devices.*simulate|simulate.*devices")

# Bad input: exit code 2 AND a message naming what is wrong (PASS_REGULAR_EXPRESSION alone
# would ignore the exit code, so the check is done in the shell).
function(lightloc_cli_error_test name pattern)
  add_test(NAME ${name} COMMAND sh -c
    "out=$(\"$@\" 2>&1); rc=$?; printf '%s\\n' \"$out\"; test $rc -eq 2 && printf '%s' \"$out\" | grep -q -- '${pattern}'"
    lightloc-cli ${ARGN})
endfunction()
lightloc_cli_error_test(cli.bad_manifest_exits_2 "bad_manifest.json" ${cli} dataset ${tmp}/bad_manifest.json)
lightloc_cli_error_test(cli.missing_manifest_exits_2 "does_not_exist.json" ${cli} dataset ${tmp}/does_not_exist.json)
lightloc_cli_error_test(cli.unknown_device_exits_2 "LIGHTLOC_DEVICE=no-such-gpu" env LIGHTLOC_DEVICE=no-such-gpu ${cli} devices)
lightloc_cli_error_test(cli.missing_scene_exits_2 "no_scene.json" ${cli} simulate --scene ${tmp}/no_scene.json --out ${tmp}/sim)

add_test(NAME cli.balm_manifest_summary COMMAND ${cli} dataset ${PROJECT_SOURCE_DIR}/data/balm.json)
set_tests_properties(cli.balm_manifest_summary PROPERTIES PASS_REGULAR_EXPRESSION "frames +120")
