# ops/: tensors and differentiable operators. Each operator is ops/<name>.{h,cpp} (launcher and CPU
# reference) + shaders/<name>*.comp + tests/ops/<name>_test.cpp.
add_library(lightloc_ops STATIC
  elementwise.cpp
  gemm.cpp
  reduce.cpp
  tensor.cpp)
target_link_libraries(lightloc_ops PUBLIC lightloc_runtime)
target_link_libraries(lightloc INTERFACE lightloc_ops)
