# The sparse convolution engine (ops/sparse/): maps, hash tables, convolution, pooling.
file(GLOB LIGHTLOC_SPARSE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
lightloc_add_test(lightloc_sparse_test
  SOURCES ${LIGHTLOC_SPARSE_TEST_SOURCES}
  LIBS lightloc_sparse
  GPU)
# The convolution kernels (the pair-list ones too) again at lavapipe's 512-bit width, where a
# subgroup has 16 lanes (the tiled kernel too: it must not depend on the subgroup size).
add_test(NAME ops.sparse.subgroup16
  COMMAND lightloc_sparse_test --gtest_filter=SparseConvTest.*:SparseConvPairsTest.*:SparsePoolingTest.*:SparseConvTiledTest.AwkwardShapesEveryTile:SparseConvTiledTest.EpilogueMirrorAndOrderedRows
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(ops.sparse.subgroup16 PROPERTIES
  ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1;LP_NATIVE_VECTOR_WIDTH=512"
  TIMEOUT 600)
# Voxelization, kernel maps, convolution and the adopted-device path with the layer's
# synchronization validation (LIGHTLOC_SYNC_VALIDATION, docs/environment.md): it must stay silent.
add_test(NAME ops.sparse.sync_validation
  COMMAND lightloc_sparse_test --gtest_filter=CoordinateMapTest.*:SparseConvTest.ForwardAndGradientsMatchDenseConvolution:SparseConvTest.HandBuiltWeightLayout:AdoptedDeviceTest.*
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(ops.sparse.sync_validation PROPERTIES
  ENVIRONMENT "LIGHTLOC_SYNC_VALIDATION=1;LP_NUM_THREADS=1"
  TIMEOUT 600)
# The convolution tests again with LIGHTLOC_KERNELS=gpu: layers that do not choose run the tiled kernel.
add_test(NAME ops.sparse.tiled_env
  COMMAND lightloc_sparse_test --gtest_filter=SparseConvTest.ForwardAndGradientsMatchDenseConvolution:SparseConvTest.HandBuiltWeightLayout:SparseConvTest.ChunkedBindingsAndSplitsMatchUnchunked:SparseConvTest.RerunsAreBitIdentical
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(ops.sparse.tiled_env PROPERTIES
  ENVIRONMENT "LIGHTLOC_VALIDATION=1;LP_NUM_THREADS=1;LIGHTLOC_KERNELS=gpu"
  TIMEOUT 600)
lightloc_label_tests(gpu TESTS ops.sparse.subgroup16 ops.sparse.sync_validation ops.sparse.tiled_env)
