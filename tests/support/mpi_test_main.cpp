// main() for the tests that run under `mpirun -np N` (label mpi): every rank runs every test (the
// collectives need them all), rank 0 alone prints, and the job fails when any rank failed. The
// number of ranks the test was registered with comes in LIGHTLOC_TEST_RANKS, so a launch that
// silently gave one rank fails instead of testing nothing.
#include "lightloc/parallel/communicator.h"

#include <gtest/gtest.h>

#include <cstdlib>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // lavapipe at its own 256-bit width on every host, so that the suite does not depend on the CPU
  // (runtime/lavapipe_width.h would take 512 where it has AVX-512); a test's own
  // LP_NATIVE_VECTOR_WIDTH=512 still wins (the 16-lane reruns), and the CLI tests run the default.
  setenv("LIGHTLOC_LAVAPIPE_WIDTH", "256", 0);
  lightloc::parallel::Communicator& comm = lightloc::parallel::processCommunicator();
  if (!comm.isRoot()) {
    ::testing::TestEventListeners& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const char* expected = std::getenv("LIGHTLOC_TEST_RANKS");
  if (expected && std::atoi(expected) != comm.size()) {
    if (comm.isRoot()) std::fprintf(stderr, "mpi test: %d ranks, expected %s\n", comm.size(), expected);
    return 1;
  }
  int64_t failed = RUN_ALL_TESTS() != 0 ? 1 : 0;
  comm.allreduceSum(std::span<int64_t>(&failed, 1));
  return failed ? 1 : 0;
}
