# lightloc_parallel: the ranks of a data-parallel job (docs/scale-out.md). MPI is optional: with
# Open MPI (libopenmpi-dev) found, mpirun-launched processes join MPI_COMM_WORLD; without it the
# library builds the single-process job only and refuses an mpirun launch by name.
add_library(lightloc_parallel STATIC communicator.cpp ordered_sum.cpp rank_device.cpp)
target_link_libraries(lightloc_parallel PUBLIC lightloc_headers lightloc_runtime)
# FindMPI probes the C compiler wrappers, so C must be enabled.
enable_language(C)
option(LIGHTLOC_MPI "Build the MPI transport when MPI is found" ON)
if(LIGHTLOC_MPI)
  find_package(MPI COMPONENTS C QUIET)
endif()
if(MPI_C_FOUND)
  target_sources(lightloc_parallel PRIVATE mpi_communicator.cpp)
  target_link_libraries(lightloc_parallel PRIVATE MPI::MPI_C)
  # The C API only: Open MPI and MPICH otherwise pull in their deprecated C++ bindings.
  target_compile_definitions(lightloc_parallel PRIVATE LIGHTLOC_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  set(LIGHTLOC_HAVE_MPI ON CACHE INTERNAL "MPI transport built")
  message(STATUS "LightLoc-VK: MPI transport on (MPI ${MPI_C_VERSION})")
else()
  set(LIGHTLOC_HAVE_MPI OFF CACHE INTERNAL "MPI transport built")
  message(STATUS "LightLoc-VK: MPI not found: single-process training only (install libopenmpi-dev)")
endif()
target_link_libraries(lightloc INTERFACE lightloc_parallel)
