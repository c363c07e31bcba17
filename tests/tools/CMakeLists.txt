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
# Every device says whether it can run LightLoc-VK; the chosen one (*) must be able to.
add_test(NAME cli.devices_say_whether_they_can_run COMMAND ${cli} devices)
set_tests_properties(cli.devices_say_whether_they_can_run PROPERTIES
  PASS_REGULAR_EXPRESSION "\\* \\[[0-9]+\\][^\n]*\n(      [^\n]*\n)*      can run LightLoc-VK: yes")

# lavapipe's vector width: the default follows the CPU (AVX-512: 512 bits), overrides are obeyed.
add_test(NAME cli.devices_report_lavapipe_width
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lavapipe_width.sh ${cli})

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
lightloc_cli_error_test(cli.bad_memory_limit_exits_2 "LIGHTLOC_MEMORY_LIMIT_MIB=.lots." env LIGHTLOC_MEMORY_LIMIT_MIB=lots ${cli} devices)
add_test(NAME cli.devices_report_the_memory_budget COMMAND ${cli} devices)
set_tests_properties(cli.devices_report_the_memory_budget PROPERTIES
  PASS_REGULAR_EXPRESSION "device-local memory [0-9]+ MiB \\([0-9]+ MiB free to LightLoc-VK, ")
lightloc_cli_error_test(cli.missing_scene_exits_2 "no_scene.json" ${cli} simulate --scene ${tmp}/no_scene.json --out ${tmp}/sim)

add_test(NAME cli.balm_manifest_summary COMMAND ${cli} dataset ${PROJECT_SOURCE_DIR}/data/balm.json)
set_tests_properties(cli.balm_manifest_summary PROPERTIES PASS_REGULAR_EXPRESSION "frames +120")

# localize / eval. A tiny generic-format sequence (3 PCD scans, TUM ground truth at x = 0, 1, 2)
# and a KITTI trajectory 0.3 m off in x, so the scored table must show 0.300 m.
set(evalset ${tmp}/evalset)
file(MAKE_DIRECTORY ${evalset})
foreach(i 0 1 2)
  file(WRITE ${evalset}/00000${i}.pcd "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3\n4 5 6\n7 8 9\n")
endforeach()
file(WRITE ${evalset}/poses.tum "1.0 0 0 0 0 0 0 1\n1.1 1 0 0 0 0 0 1\n1.2 2 0 0 0 0 0 1\n")
file(WRITE ${tmp}/eval_manifest.json "{\"name\": \"tiny\", \"sensor\": \"test\", \"voxel_size\": 0.25, \"train\": [], \"test\": [{\"name\": \"tiny-test\", \"path\": \"evalset\", \"format\": \"generic\", \"options\": {\"poses\": \"poses.tum\", \"pose_format\": \"tum\"}}]}")
file(WRITE ${tmp}/pred.kitti.txt "1 0 0 0.3 0 1 0 0 0 0 1 0\n1 0 0 1.3 0 1 0 0 0 0 1 0\n1 0 0 2.3 0 1 0 0 0 0 1 0\n")
file(WRITE ${tmp}/short.kitti.txt "1 0 0 0.3 0 1 0 0 0 0 1 0\n1 0 0 1.3 0 1 0 0 0 0 1 0\n")

add_test(NAME cli.help_lists_localize_and_eval COMMAND ${cli} --help)
set_tests_properties(cli.help_lists_localize_and_eval PROPERTIES PASS_REGULAR_EXPRESSION "eval.*localize")

# Exit 0, the error table with the 0.3 m offset, and the metrics file and a plot on disk.
add_test(NAME cli.eval_trajectory_prints_table COMMAND sh -c
  "out=$(\"$@\" 2>&1); rc=$?; printf '%s\\n' \"$out\"; test $rc -eq 0 && printf '%s' \"$out\" | grep -qE -- 'tiny-test +3 +0 +0\\.300 +0\\.300 +0\\.000 +0\\.000 +100\\.0% +100\\.0%' && grep -q '\"median\": 0.3' ${tmp}/eval_out/metrics.json && test -s ${tmp}/eval_out/tiny-test.trajectory.svg && test -s ${tmp}/eval_out/tiny-test.gt.kitti.txt"
  lightloc-cli ${cli} eval --manifest ${tmp}/eval_manifest.json --trajectory ${tmp}/pred.kitti.txt --out ${tmp}/eval_out)
lightloc_cli_error_test(cli.localize_missing_model_exits_2 "no_model.llt"
  ${cli} localize --model ${tmp}/no_model.llt --manifest ${tmp}/eval_manifest.json --out ${tmp}/loc_out)
lightloc_cli_error_test(cli.eval_missing_model_exits_2 "no_model.llt"
  ${cli} eval --model ${tmp}/no_model.llt --manifest ${tmp}/eval_manifest.json --out ${tmp}/eval_out)
lightloc_cli_error_test(cli.eval_needs_model_or_trajectory_exits_2 "exactly one of --model"
  ${cli} eval --manifest ${tmp}/eval_manifest.json --out ${tmp}/eval_out2)
lightloc_cli_error_test(cli.eval_short_trajectory_exits_2 "2 KITTI poses for the 3 frames"
  ${cli} eval --manifest ${tmp}/eval_manifest.json --trajectory ${tmp}/short.kitti.txt --out ${tmp}/eval_out3)
lightloc_cli_error_test(cli.eval_unknown_sequence_exits_2 "no test sequence is named .nope."
  ${cli} eval --manifest ${tmp}/eval_manifest.json --sequence nope --trajectory ${tmp}/pred.kitti.txt --out ${tmp}/eval_out4)

# The whole pipeline through the CLI on a few simulated frames (tiny random encoder).
add_test(NAME cli.end_to_end_simulate_train_localize_eval
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/end_to_end.sh ${cli} ${tmp}/end_to_end)
set_tests_properties(cli.end_to_end_simulate_train_localize_eval PROPERTIES ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1")
lightloc_cli_error_test(cli.train_missing_encoder_exits_2 "no_encoder.llt"
  ${cli} train --manifest ${PROJECT_SOURCE_DIR}/data/balm.json --out ${tmp}/never.llt --encoder ${tmp}/no_encoder.llt)
lightloc_cli_error_test(cli.train_bad_manifest_exits_2 "bad_manifest.json"
  ${cli} train --manifest ${tmp}/bad_manifest.json --out ${tmp}/never.llt --random-encoder)
lightloc_cli_error_test(cli.train_too_many_classes_exits_2 "use fewer classes"
  ${cli} train --manifest ${PROJECT_SOURCE_DIR}/data/balm.json --out ${tmp}/never.llt --random-encoder --classes 500)
# An output folder that cannot be created is refused before any encoder pass.
lightloc_cli_error_test(cli.train_unwritable_out_exits_2 "cannot create the folder"
  ${cli} train --manifest ${PROJECT_SOURCE_DIR}/data/balm.json --out /proc/lightloc/never.llt --random-encoder)

# The training commands under mpirun (issue 17): same weights as one process, one writer, resume
# with another number of ranks, a failing rank ends the job (labels gpu, e2e and mpi).
if(LIGHTLOC_HAVE_MPI)
  add_test(NAME cli.mpi_training_matches_one_process
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mpi_cli.sh ${cli} ${tmp}/mpi_cli ${MPIEXEC_EXECUTABLE})
  set_tests_properties(cli.mpi_training_matches_one_process PROPERTIES
    ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1" LABELS "gpu;e2e;mpi" PROCESSORS 2 TIMEOUT 900)
endif()

# Issue 18 (reliability) through the CLI: a scene and a tiny model made once (fixture), then
# one test per defect (tests/tools/reliability.sh).
set(reliability sh ${CMAKE_CURRENT_SOURCE_DIR}/reliability.sh ${cli} ${tmp}/reliability)
add_test(NAME cli.reliability_setup COMMAND ${reliability} setup)
set_tests_properties(cli.reliability_setup PROPERTIES FIXTURES_SETUP reliability
  ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1")
foreach(case eval_goes_on dataset_flags out_is_folder stale_temporaries)
  add_test(NAME cli.reliability_${case} COMMAND ${reliability} ${case})
  set_tests_properties(cli.reliability_${case} PROPERTIES FIXTURES_REQUIRED reliability
    ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1")
endforeach()
# A manifest that is a folder gave exit 1 "basic_filebuf::underflow"; output-folder errors exit 2.
file(MAKE_DIRECTORY ${tmp}/folder_manifest.json)
lightloc_cli_error_test(cli.dataset_folder_manifest_exits_2 "folder_manifest.json: is a folder"
  ${cli} dataset ${tmp}/folder_manifest.json)
file(WRITE ${tmp}/out_is_a_file "x")
lightloc_cli_error_test(cli.eval_out_is_a_file_exits_2 "--out: cannot create the folder"
  ${cli} eval --manifest ${tmp}/eval_manifest.json --trajectory ${tmp}/pred.kitti.txt --out ${tmp}/out_is_a_file)
# An invalid RSD schedule is refused before the encoder passes (it was found after them).
add_test(NAME cli.train_bad_rsd_exits_2_before_encoding COMMAND sh -c
  "out=$(\"$@\" 2>&1); rc=$?; printf '%s\\n' \"$out\"; test $rc -eq 2 && printf '%s' \"$out\" | grep -q 'RSD config' && ! printf '%s' \"$out\" | grep -q Encoding"
  lightloc-cli ${cli} train --manifest ${PROJECT_SOURCE_DIR}/data/balm.json --out ${tmp}/never.llt --random-encoder --scr-epochs 6)
set_tests_properties(cli.train_bad_rsd_exits_2_before_encoding PROPERTIES TIMEOUT 60)

# Labels (cmake/Testing.cmake): every test here is e2e; cpu where the command opens no Vulkan
# device on its way to the result (checked by running them with no Vulkan driver), gpu otherwise.
lightloc_label_tests(gpu E2E TESTS
  cli.devices_lists_lavapipe cli.unknown_device_exits_2 cli.end_to_end_simulate_train_localize_eval
  cli.train_too_many_classes_exits_2 cli.train_bad_rsd_exits_2_before_encoding
  cli.reliability_setup cli.reliability_eval_goes_on cli.reliability_dataset_flags cli.reliability_out_is_folder
  cli.reliability_stale_temporaries cli.devices_say_whether_they_can_run cli.bad_memory_limit_exits_2
  cli.devices_report_the_memory_budget)
# After the labels above, which replace a test's LABELS: the one test that expects lavapipe itself.
set_property(TEST cli.devices_lists_lavapipe APPEND PROPERTY LABELS lavapipe-only)
lightloc_label_tests(gpu E2E TESTS cli.devices_report_lavapipe_width)
set_property(TEST cli.devices_report_lavapipe_width APPEND PROPERTY LABELS lavapipe-only)
lightloc_label_tests(cpu E2E TESTS
  cli.help_lists_commands cli.bad_manifest_exits_2 cli.missing_manifest_exits_2 cli.missing_scene_exits_2
  cli.balm_manifest_summary cli.help_lists_localize_and_eval cli.eval_trajectory_prints_table
  cli.eval_needs_model_or_trajectory_exits_2 cli.eval_short_trajectory_exits_2 cli.eval_unknown_sequence_exits_2
  cli.train_missing_encoder_exits_2 cli.train_bad_manifest_exits_2 cli.dataset_folder_manifest_exits_2
  cli.eval_out_is_a_file_exits_2 cli.localize_missing_model_exits_2 cli.eval_missing_model_exits_2
  cli.train_unwritable_out_exits_2)
