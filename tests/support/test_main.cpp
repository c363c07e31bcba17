// main() for every test executable: runs GoogleTest. GPU tests add their own checks through
// tests/support/gpu_test.h (validation messages fail the test).
#include <gtest/gtest.h>

#include <cstdlib>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // lavapipe at its own 256-bit width on every host, so that the suite does not depend on the CPU
  // (runtime/lavapipe_width.h would take 512 where it has AVX-512); a test's own
  // LP_NATIVE_VECTOR_WIDTH=512 still wins (the 16-lane reruns), and the CLI tests run the default.
  setenv("LIGHTLOC_LAVAPIPE_WIDTH", "256", 0);
  return RUN_ALL_TESTS();
}
