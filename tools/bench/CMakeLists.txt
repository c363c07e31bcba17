# lightloc-bench: benchmarks with side-by-side peers. Built for the host CPU (-march=native) so
# that the Eigen peer uses the CPU's full vector width: a peer built for a generic x86-64 would
# make the comparison flatter us.
find_package(OpenMP REQUIRED)
file(GLOB LIGHTLOC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(lightloc_bench ${LIGHTLOC_BENCH_SOURCES})
set_target_properties(lightloc_bench PROPERTIES OUTPUT_NAME lightloc-bench RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# -Wno-maybe-uninitialized: GCC 12 false positives inside its own AVX-512 headers, used by Eigen.
target_compile_options(lightloc_bench PRIVATE -march=native -Wno-maybe-uninitialized)
target_link_libraries(lightloc_bench PRIVATE lightloc_ops lightloc_sparse CLI11::CLI11 OpenMP::OpenMP_CXX)
# lightloc-bench heads trains the regression head: the model and trainer layers; inference localizes.
target_link_libraries(lightloc_bench PRIVATE lightloc_model lightloc_train lightloc_localize)
# The training and inference benchmarks pass Eigen-holding library types (poses, points) across
# the library boundary: they must see the same Eigen alignment as the libraries, i.e. their
# (generic) target, not the host's AVX-512, or the two disagree on struct layouts.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/training_bench.cpp ${CMAKE_CURRENT_SOURCE_DIR}/inference_bench.cpp
                            ${CMAKE_CURRENT_SOURCE_DIR}/exchange_bench.cpp ${CMAKE_CURRENT_SOURCE_DIR}/pretrain_bench.cpp
                            PROPERTIES COMPILE_OPTIONS "-march=x86-64")
