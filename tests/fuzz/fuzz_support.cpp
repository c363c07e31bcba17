// Scratch files of the fuzz targets.
#include "tests/fuzz/fuzz_support.h"

#include "lightloc/data/warnings.h"

#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace lightloc::fuzz {

const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("lightloc-fuzz-" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    data::setWarningHandler([](const std::string&) {});
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratchDir(), ec);
    });
    return d;
  }();
  return dir;
}

std::filesystem::path writeScratchFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::filesystem::path file = scratchDir() / name;
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) fail("cannot write the scratch file " + file.string());
  return file;
}

bool verbose() {
  static const bool on = std::getenv("LIGHTLOC_FUZZ_VERBOSE") != nullptr;
  return on;
}

void fail(const std::string& what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what.c_str());
  std::abort();
}

}  // namespace lightloc::fuzz
