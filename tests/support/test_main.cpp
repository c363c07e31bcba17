// main() for every test executable: runs GoogleTest. GPU tests add their own checks through
// tests/support/gpu_test.h (validation messages fail the test).
#include <gtest/gtest.h>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
