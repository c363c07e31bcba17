// Temporary file, fsync, rename, fsync of the folder.
#include "base/atomic_file.h"

#include "base/error.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace lightloc {

void writeFileAtomically(const std::filesystem::path& file, std::string_view bytes) {
  const std::filesystem::path tmp = file.string() + ".tmp" + std::to_string(::getpid());
  std::FILE* out = std::fopen(tmp.c_str(), "wb");
  if (!out) throw InputError(file.string() + ": cannot create " + tmp.string() + ": " + std::strerror(errno));
  bool ok = std::fwrite(bytes.data(), 1, bytes.size(), out) == bytes.size();
  ok = ok && std::fflush(out) == 0;
  ok = ok && ::fsync(::fileno(out)) == 0;
  const int saved = errno;
  // fclose flushes too; its failure (e.g. disk full) must not be mistaken for success.
  ok = std::fclose(out) == 0 && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    throw InputError(file.string() + ": write failed (disk full?): " + std::strerror(saved ? saved : errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(file.string() + ": cannot rename " + tmp.string() + " into place: " + ec.message());
  }
  // The rename lives in the folder's metadata: without this a power loss may forget it.
  const std::filesystem::path folder = std::filesystem::absolute(file).parent_path();
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    ::fsync(dir);  // best effort: some file systems refuse fsync on folders
    ::close(dir);
  }
}

}  // namespace lightloc
