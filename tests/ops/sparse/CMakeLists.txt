# The sparse convolution engine (ops/sparse/): maps, hash tables, convolution, pooling.
file(GLOB LIGHTLOC_SPARSE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
lightloc_add_test(lightloc_sparse_test
  SOURCES ${LIGHTLOC_SPARSE_TEST_SOURCES}
  LIBS lightloc_sparse
  GPU)
