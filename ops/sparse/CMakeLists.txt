# ops/sparse/: the sparse 3-D convolution engine with MinkowskiEngine semantics (coordinate maps,
# device hash tables, kernel maps, convolution forward/backward, pooling). Shaders are listed in
# shaders/sparse.shaders.cmake.
file(GLOB LIGHTLOC_SPARSE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lightloc_sparse STATIC ${LIGHTLOC_SPARSE_SOURCES})
target_link_libraries(lightloc_sparse PUBLIC lightloc_ops)
target_link_libraries(lightloc INTERFACE lightloc_sparse)
