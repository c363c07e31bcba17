// Writing result files so that a crash never leaves a half-written file behind.
#pragma once

#include <filesystem>
#include <string_view>

namespace lightloc::localize {

// Writes `content` to `<path>.tmp` and renames it over `path`; throws lightloc::Error naming the
// file when it cannot be written. Creates no directories: the caller owns the output layout.
void writeFileAtomically(const std::filesystem::path& path, std::string_view content);

}  // namespace lightloc::localize
