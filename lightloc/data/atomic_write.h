// Crash-safe file output: contents go to <file>.tmp first and are renamed over <file>.
#pragma once

#include <filesystem>
#include <string_view>

namespace lightloc::data {

// Writes `contents` to `file` through `<file>.tmp` + rename; throws InputError naming the file on failure.
void writeFileAtomically(const std::filesystem::path& file, std::string_view contents);

}  // namespace lightloc::data
