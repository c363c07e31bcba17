// Output checks and stale temporary files.
#include "lightloc/data/output_files.h"

#include "base/error.h"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

#include <unistd.h>

namespace lightloc::data {

namespace {

// True when `text` is a pid (digits only) of a process that still runs.
bool livePid(const std::string& text) {
  if (text.empty() || text.size() > 9 || text.find_first_not_of("0123456789") != std::string::npos) return false;
  const pid_t pid = static_cast<pid_t>(std::stol(text));
  if (pid <= 0) return false;
  if (pid == ::getpid()) return false;  // this process has not started writing yet: it is an old run's
  return ::kill(pid, 0) == 0 || errno == EPERM;
}

}  // namespace

void checkOutputFile(const std::filesystem::path& file, const std::string& option) {
  const std::string where = option + ": " + file.string();
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw InputError(where + ": is a folder; give a file name");
  const std::filesystem::path folder = std::filesystem::absolute(file).parent_path();
  if (!std::filesystem::is_directory(folder, ec)) {
    throw InputError(where + ": the folder " + folder.string() + " does not exist");
  }
  const std::filesystem::path probe = file.string() + ".tmp" + std::to_string(::getpid());
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) throw InputError(where + ": cannot be written: " + std::strerror(errno));
  std::fclose(f);
  std::remove(probe.c_str());
}

void createOutputFolder(const std::filesystem::path& folder, const std::string& option) {
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (!ec && !std::filesystem::is_directory(folder, ec)) ec = std::make_error_code(std::errc::not_a_directory);
  if (ec) throw InputError(option + ": cannot create the folder " + folder.string() + ": " + ec.message());
}

std::vector<std::filesystem::path> removeStaleTemporaries(const std::filesystem::path& file) {
  std::vector<std::filesystem::path> removed;
  const std::filesystem::path absolute = std::filesystem::absolute(file);
  const std::filesystem::path folder = absolute.parent_path();
  const std::string prefix = absolute.filename().string() + ".tmp";
  std::error_code ec;
  std::filesystem::directory_iterator it(folder, ec);
  if (ec) return removed;
  for (const auto& entry : it) {
    const std::string name = entry.path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0 || !entry.is_regular_file(ec)) continue;
    const std::string pid = name.substr(prefix.size());
    const bool ours = pid.empty() || (pid.find_first_not_of("0123456789") == std::string::npos && !livePid(pid));
    if (ours && std::filesystem::remove(entry.path(), ec)) removed.push_back(entry.path());
  }
  return removed;
}

}  // namespace lightloc::data
