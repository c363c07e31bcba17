# The job's pieces that need no other rank (label cpu).
lightloc_add_test(lightloc_parallel_tests
  SOURCES parallel_test.cpp
  LIBS lightloc_parallel)
# The MPI transport itself, under mpirun -np 2 and 3 (labels cpu and mpi: no device is opened).
lightloc_add_mpi_test(lightloc_communicator_mpi_tests
  SOURCES communicator_mpi_test.cpp
  LIBS lightloc_parallel
  RANKS 2 3
  CPU)
