// Atomic file replacement: a reader never sees a half-written file, even after a crash.
#include "lightloc/data/atomic_write.h"

#include "runtime/error.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace lightloc::data {

void writeFileAtomically(const std::filesystem::path& file, std::string_view contents) {
  std::filesystem::path tmp = file;
  tmp += ".tmp";
  std::FILE* out = std::fopen(tmp.c_str(), "wb");
  if (!out) throw InputError(tmp.string() + ": cannot open for writing: " + std::strerror(errno));
  const bool written = std::fwrite(contents.data(), 1, contents.size(), out) == contents.size();
  // fclose flushes; its failure (e.g. disk full) must not be mistaken for success.
  const bool closed = std::fclose(out) == 0;
  if (!written || !closed) {
    std::remove(tmp.c_str());
    throw InputError(tmp.string() + ": write failed: " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(file.string() + ": cannot rename " + tmp.string() + " into place: " + ec.message());
  }
}

}  // namespace lightloc::data
