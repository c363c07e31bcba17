// Paths used by tests: a fresh temporary directory per test, and the shared real data.
#pragma once

#include <filesystem>

namespace lightloc::test {

// Creates and returns an empty directory unique to the running test (removed at process exit
// only when the test passed, so failures can be inspected).
std::filesystem::path makeTempDir();

// Root of the shared real data (../shared/data next to the repository, or $LIGHTLOC_SHARED_DATA).
std::filesystem::path sharedDataDir();

}  // namespace lightloc::test
