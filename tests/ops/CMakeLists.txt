# One executable for all dense operators, the tensor and the network layer: every
# tests/ops/{,tensor/,nn/}*_test.cpp is part of it.
file(GLOB LIGHTLOC_OPS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/tensor/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/nn/*.cpp)
lightloc_add_test(lightloc_ops_test
  SOURCES ${LIGHTLOC_OPS_TEST_SOURCES}
  LIBS lightloc_ops lightloc_nn
  GPU
  SLOW GemmEpilogueTest.MaskAndASumsOnAwkwardShapes GemmEpilogueTest.ASumsOverChunkedReductionAndRows)
# The GEMM tests again at lavapipe's 512-bit width, where a subgroup has 16 lanes (the tiled
# kernels too: they must not depend on the subgroup size).
add_test(NAME ops.gemm.subgroup16
  COMMAND lightloc_ops_test --gtest_filter=GemmTest.AwkwardShapesAllTransposes:GemmTest.BiasReluAccumulate:GemmTest.MoreThan65535WorkgroupsAlongOneAxis:GemmTest.ExpectedSubgroupSize:GemmTiledTest.EpiloguesWithAndWithoutSplit:GemmTiledTest.SplitKIsBitIdenticalFromRunToRun
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(ops.gemm.subgroup16 PROPERTIES
  ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1;LP_NATIVE_VECTOR_WIDTH=512;LIGHTLOC_EXPECT_SUBGROUP=16"
  TIMEOUT 600)
lightloc_label_tests(gpu SLOW TESTS ops.gemm.subgroup16)
# The GEMM and Linear tests again with LIGHTLOC_KERNELS=gpu: every call that does not choose its
# kernel family runs the tiled GEMM (shared memory, split-K), as it does by default on GPUs.
add_test(NAME ops.gemm.tiled_env
  COMMAND lightloc_ops_test --gtest_filter=GemmTest.AwkwardShapesAllTransposes:GemmTest.EmptyShapes:GemmTest.BiasReluAccumulate:GemmTest.ChunkingRespectsBindingLimit:GemmTest.LinearLayerShapesAtSmallScale:GemmTest.DeterministicBitIdentical:GemmTest.PaddingColumnsStayZero:GemmEpilogueTest.OutputOverSeveralBindingsInRowDispatches:GemmEpilogueTest.EmptyReductionGivesZeroSums:GemmEpilogueTest.DeterministicBitIdentical:GemmEpilogueTest.AutoPathsOnCpuDevicesTransposeForTheNnKernel:GemmTiledTest.EnvironmentSelectsTheFamily:LinearTest.*
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(ops.gemm.tiled_env PROPERTIES
  ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1;LIGHTLOC_KERNELS=gpu"
  TIMEOUT 600)
lightloc_label_tests(gpu TESTS ops.gemm.tiled_env)
