// Checks on the files and folders a command will write, made before any heavy work, and the
// removal of temporary files a killed writer left behind. Temporary names are those of the two
// writer: "<file>.tmp<pid>" (base/atomic_file.h), and "<file>.tmp" of older versions.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace lightloc::data {

// Throws InputError "<option>: <file>: ..." unless `file` can be written: it must not be a
// folder, its folder must exist, and a file can be created there (tried and removed at once).
void checkOutputFile(const std::filesystem::path& file, const std::string& option);

// Creates `folder` (and its parents) for output; InputError "<option>: cannot create the folder
// ...: <reason>" when it cannot be created or is a file.
void createOutputFolder(const std::filesystem::path& folder, const std::string& option);

// Removes "<file>.tmp" and every "<file>.tmp<pid>" whose process is gone (a run of the same
// output that was killed while writing); a live pid's file is another run's and is kept.
// Returns the removed paths (the caller may report them).
std::vector<std::filesystem::path> removeStaleTemporaries(const std::filesystem::path& file);

}  // namespace lightloc::data
