// What the fuzz targets share: readers take paths, so each input is first written to a scratch
// file of this process; the errors a reader documents (InputError) are expected, anything else
// (a crash, a sanitizer report, another exception escaping) is a finding.
#pragma once

#include "base/error.h"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

namespace lightloc::fuzz {

// This process's scratch folder (created on first use, removed at exit); warnings are silenced
// from then on, since a line on stderr per input would slow the fuzzer down tenfold.
const std::filesystem::path& scratchDir();

// Writes `size` bytes to scratchDir()/name (parent folders created) and returns its path.
std::filesystem::path writeScratchFile(const std::string& name, const uint8_t* data, size_t size);

// Whether LIGHTLOC_FUZZ_VERBOSE is set: expected errors are then printed (to see where seeds stop).
bool verbose();

// Runs `read`, swallowing the InputError a reader throws for a bad file; other exceptions escape.
template <class F>
void expectInputError(F&& read) {
  try {
    read();
  } catch (const InputError& e) {
    if (verbose()) std::fprintf(stderr, "expected error: %s\n", e.what());
  }
}

// Aborts with `what` on stderr: a broken invariant of a reader's result, reported as a finding.
[[noreturn]] void fail(const std::string& what);

}  // namespace lightloc::fuzz
