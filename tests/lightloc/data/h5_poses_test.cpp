// The HDF5 pose reader's isolation: libhdf5 runs in a child process, so a file it crashes on is an
// InputError naming the file and this process goes on; poses come back bit-exact. Also the child
// process runner itself (signals, exit codes, timeouts, replies larger than a pipe's buffer).
#include "lightloc/data/h5_poses.h"
#include "lightloc/data/child_process.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>
#include <thread>

namespace lightloc::data {
namespace {

using namespace std::chrono_literals;

// Two poses written by the test, read back through the child.
std::filesystem::path writeTwoPoses(const std::filesystem::path& dir) {
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = Eigen::Isometry3d::Identity();
  a.translation() << 5.0e5, 5.7e6, 0.1;  // UTM-sized, so that any rounding on the way would show
  b.linear() = test::eulerZyx(0.1, -0.2, 0.3);
  b.translation() << 1.0 / 3.0, 2.0, 3.0;
  const auto file = dir / "poses.h5";
  test::writeH5(file, {10, 20}, {test::rowMajor3x4(a), test::rowMajor3x4(b)}, false);
  return file;
}

TEST(H5Poses, FileLibhdf5CrashesOnIsAnInputErrorAndTheCallerGoesOn) {
  // libhdf5 1.10.8 SEGVs in H5Lexists on this file's corrupt root-group heap (docs/testing.md).
  const std::filesystem::path crasher = std::filesystem::path(LIGHTLOC_SOURCE_DIR) /
                                        "tests/fuzz/h5_poses/libhdf5-crashes/local-heap-segv-in-H5Lexists.h5";
  ASSERT_TRUE(std::filesystem::exists(crasher)) << crasher;
  for (const auto layout : {H5PoseLayout::kRowMajor3x4, H5PoseLayout::kRotationThenTranslation}) {
    test::expectInputError([&] { readH5Poses(crasher, layout); },
                           {crasher.string(), "libhdf5 could not read the file", "corrupt", "signal"});
  }
  // Still alive, and libhdf5 still usable here.
  const H5Poses poses = readH5Poses(writeTwoPoses(lightloc::test::makeTempDir()), H5PoseLayout::kRowMajor3x4);
  EXPECT_EQ(poses.poses.size(), 2u);
}

TEST(H5Poses, PosesComeBackFromTheChildBitExact) {
  const auto file = writeTwoPoses(lightloc::test::makeTempDir());
  const H5Poses isolated = readH5Poses(file, H5PoseLayout::kRowMajor3x4);
  const H5Poses direct = readH5PosesInProcess(file, H5PoseLayout::kRowMajor3x4);
  ASSERT_EQ(isolated.poses.size(), 2u);
  EXPECT_EQ(isolated.timestamps_us, direct.timestamps_us);
  for (size_t i = 0; i < 2; ++i) EXPECT_TRUE(isolated.poses[i].matrix() == direct.poses[i].matrix()) << i;
}

TEST(H5Poses, ErrorsOfTheReaderInTheChildKeepTheirMessage) {
  const auto file = lightloc::test::makeTempDir() / "short.h5";
  test::writeH5(file, {10, 20}, {std::vector<double>(12, 0.0)}, false);
  test::expectInputError([&] { readH5Poses(file, H5PoseLayout::kRowMajor3x4); },
                         {file.string(), "2 valid_timestamps but 1 poses"});
}

TEST(ChildProcess, ReplyLargerThanAPipeBufferArrivesWhole) {
  std::string big(3 << 20, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 131);
  EXPECT_EQ(runInChildProcess([&] { return big; }, 60s), big);
}

TEST(ChildProcess, SignalsExitCodesAndTimeoutsAreFailures) {
  try {
    runInChildProcess(
        []() -> std::string {
          std::raise(SIGSEGV);
          return "";
        },
        60s);
    ADD_FAILURE() << "no failure";
  } catch (const ChildProcessFailure& e) {
    EXPECT_NE(std::string(e.what()).find("signal 11"), std::string::npos) << e.what();
  }
  try {
    runInChildProcess([]() -> std::string { std::_Exit(5); }, 60s);
    ADD_FAILURE() << "no failure";
  } catch (const ChildProcessFailure& e) {
    EXPECT_NE(std::string(e.what()).find("status 5"), std::string::npos) << e.what();
  }
  try {
    runInChildProcess(
        []() -> std::string {
          std::this_thread::sleep_for(30s);
          return "";
        },
        200ms);
    ADD_FAILURE() << "no failure";
  } catch (const ChildProcessFailure& e) {
    EXPECT_NE(std::string(e.what()).find("killed"), std::string::npos) << e.what();
  }
}

TEST(ChildProcess, ExceptionsInTheChildAreRethrownByKind) {
  EXPECT_THROW(runInChildProcess([]() -> std::string { throw InputError("bad file"); }, 60s), InputError);
  try {
    runInChildProcess([]() -> std::string { throw std::length_error("vector"); }, 60s);
    ADD_FAILURE() << "no exception";
  } catch (const InputError&) {
    ADD_FAILURE() << "an internal error became an InputError";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "vector");
  }
}

}  // namespace
}  // namespace lightloc::data
