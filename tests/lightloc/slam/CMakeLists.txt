lightloc_add_test(lightloc_slam_tests
  SOURCES icp_odometry_test.cpp kalman_fusion_test.cpp trajectory_tools_test.cpp loop_trajectory.cpp
          synthetic_lidar.cpp
  LIBS lightloc_slam lightloc_train)
# The hierarchical classifier trained on a tiny simulated street, its confidence and the fusion.
lightloc_add_test(lightloc_slam_gpu_tests
  SOURCES hierarchical_fusion_test.cpp
  LIBS lightloc_slam lightloc_train lightloc_localize lightloc_sim lightloc_sim_test_scene
  GPU
  SLOW HierarchicalFusionTest.FusionRemovesMostOfTheOdometryDrift
       HierarchicalFusionTest.ConfidenceIsHighNearTrainingFramesAndLowFarFromThem
       HierarchicalFusionTest.TrainingReportsTheLevelTwoStage)

# `lightloc fuse` refuses bad input with exit 2 and a message naming it (checked in the shell, as
# tests/tools does). The model check needs no GPU work: the arguments are validated first.
if(TARGET lightloc_cli)
  set(fuse_cli $<TARGET_FILE:lightloc_cli>)
  set(fuse_tmp ${CMAKE_CURRENT_BINARY_DIR})
  file(WRITE ${fuse_tmp}/fuse_manifest.json "{\"name\": \"x\", \"train\": [], \"test\": []}")
  file(WRITE ${fuse_tmp}/fuse_not_a_model.llt "not a model")
  function(lightloc_fuse_error_test name pattern)
    add_test(NAME ${name} COMMAND sh -c
      "out=$(\"$@\" 2>&1); rc=$?; printf '%s\\n' \"$out\"; test $rc -eq 2 && printf '%s' \"$out\" | grep -q -- '${pattern}'"
      lightloc-cli ${ARGN})
  endfunction()
  lightloc_fuse_error_test(cli.fuse_missing_odometry_file_exits_2 "no_such_poses.txt"
    ${fuse_cli} fuse --model ${fuse_tmp}/fuse_not_a_model.llt --manifest ${fuse_tmp}/fuse_manifest.json
    --odometry ${fuse_tmp}/no_such_poses.txt --out ${fuse_tmp}/fuse_out)
  lightloc_fuse_error_test(cli.fuse_bad_drift_exits_2 "--drift"
    ${fuse_cli} fuse --model ${fuse_tmp}/fuse_not_a_model.llt --manifest ${fuse_tmp}/fuse_manifest.json
    --odometry icp --drift 0.01,x --out ${fuse_tmp}/fuse_out)
  lightloc_fuse_error_test(cli.fuse_bad_gate_exits_2 "--gate"
    ${fuse_cli} fuse --model ${fuse_tmp}/fuse_not_a_model.llt --manifest ${fuse_tmp}/fuse_manifest.json
    --odometry icp --gate 1.5 --out ${fuse_tmp}/fuse_out)
  lightloc_fuse_error_test(cli.fuse_missing_model_exits_2 "no_model.llt"
    ${fuse_cli} fuse --model ${fuse_tmp}/no_model.llt --manifest ${fuse_tmp}/fuse_manifest.json
    --odometry icp --out ${fuse_tmp}/fuse_out)
  lightloc_fuse_error_test(cli.fuse_empty_split_exits_2 "fuse_manifest.json"
    ${fuse_cli} fuse --model ${fuse_tmp}/fuse_not_a_model.llt --manifest ${fuse_tmp}/fuse_manifest.json
    --odometry icp --out ${fuse_tmp}/fuse_out)
  # All refused before the Localizer opens a device (checked with no Vulkan driver).
  lightloc_label_tests(cpu E2E TESTS
    cli.fuse_missing_odometry_file_exits_2 cli.fuse_bad_drift_exits_2 cli.fuse_bad_gate_exits_2
    cli.fuse_missing_model_exits_2 cli.fuse_empty_split_exits_2)
endif()
