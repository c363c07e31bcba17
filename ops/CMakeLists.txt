# ops/: the tensor (ops/tensor/: Tensor and its file format) and the differentiable operators.
# Each operator is ops/<name>.{h,cpp} (launcher and CPU reference) + shaders/<name>*.comp (listed in
# shaders/<name>.shaders.cmake or shaders/CMakeLists.txt) + tests/ops/<name>_test.cpp. Sources are
# globbed so that operators can be added independently. The network layer built on them (module,
# layers, linear, parameter arena, schedule) is ops/nn/ (lightloc_nn), above this library.
file(GLOB LIGHTLOC_OPS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tensor/*.cpp)
add_library(lightloc_ops STATIC ${LIGHTLOC_OPS_SOURCES})
find_package(ZLIB REQUIRED)
target_link_libraries(lightloc_ops PUBLIC lightloc_runtime ZLIB::ZLIB)
target_link_libraries(lightloc INTERFACE lightloc_ops)
add_subdirectory(nn)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sparse/CMakeLists.txt)
  add_subdirectory(sparse)
endif()
