// Temporary directories and shared-data location for tests.
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <unistd.h>
#include <atomic>
#include <cstdlib>
#include <string>

namespace lightloc::test {

std::filesystem::path makeTempDir() {
  static std::atomic<int> counter{0};
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "lightloc";
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  auto dir = std::filesystem::temp_directory_path() /
             ("lightloc-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path sharedDataDir() {
  if (const char* env = std::getenv("LIGHTLOC_SHARED_DATA"); env && *env) return env;
  return std::filesystem::path(LIGHTLOC_SOURCE_DIR).parent_path() / "shared" / "data";
}

}  // namespace lightloc::test
