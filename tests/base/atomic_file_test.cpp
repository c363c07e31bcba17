// base/atomic_file.h: a file is replaced whole or not at all, failures name the file and leave no
// temporary; base/env.h: unset and empty variables read as absent.
#include "base/atomic_file.h"
#include "base/env.h"
#include "base/error.h"
#include "tests/support/test_paths.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace lightloc {
namespace {

using ::testing::HasSubstr;

std::string readAll(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

size_t filesIn(const std::filesystem::path& dir) {
  return static_cast<size_t>(std::distance(std::filesystem::directory_iterator(dir), {}));
}

TEST(AtomicFile, WritesAndReplacesWholeFilesWithoutLeavingTemporaries) {
  const auto dir = test::makeTempDir();
  const auto file = dir / "out.json";
  writeFileAtomically(file, "first");
  EXPECT_EQ(readAll(file), "first");
  const std::string big(3 << 20, 'x');
  writeFileAtomically(file, big);
  EXPECT_EQ(readAll(file), big);
  writeFileAtomically(file, "");
  EXPECT_EQ(readAll(file), "");
  EXPECT_EQ(filesIn(dir), 1u) << "a temporary was left beside the file";
}

TEST(AtomicFile, FailuresNameTheFileAndKeepTheOldContents) {
  const auto dir = test::makeTempDir();
  try {
    writeFileAtomically(dir / "missing" / "out.json", "x");
    FAIL() << "writing into a missing folder succeeded";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing/out.json"));
  }
  // The target is a folder: the rename fails, the temporary goes, the folder stays.
  const auto folder = dir / "taken";
  std::filesystem::create_directory(folder);
  std::ofstream(folder / "inside") << "kept";
  EXPECT_THROW(writeFileAtomically(folder, "x"), InputError);
  EXPECT_EQ(readAll(folder / "inside"), "kept");
  EXPECT_EQ(filesIn(dir), 1u);
}

TEST(Env, UnsetAndEmptyVariablesAreAbsent) {
  ::setenv("LIGHTLOC_TEST_ENV_VALUE", "on", 1);
  ::setenv("LIGHTLOC_TEST_ENV_EMPTY", "", 1);
  ::unsetenv("LIGHTLOC_TEST_ENV_UNSET");
  EXPECT_EQ(getEnv("LIGHTLOC_TEST_ENV_VALUE"), std::optional<std::string>("on"));
  EXPECT_FALSE(getEnv("LIGHTLOC_TEST_ENV_EMPTY").has_value());
  EXPECT_FALSE(getEnv("LIGHTLOC_TEST_ENV_UNSET").has_value());
}

}  // namespace
}  // namespace lightloc
