// Parses the LIGHTLOC_* environment variables once.
#include "runtime/env.h"

#include "base/error.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

namespace lightloc::rt {

static bool isTrue(const std::optional<std::string>& v) {
  return v && (*v == "1" || *v == "on" || *v == "true" || *v == "yes");
}

static std::string defaultCacheDir() {
  if (auto xdg = getEnv("XDG_CACHE_HOME")) return (std::filesystem::path(*xdg) / "lightloc").string();
  if (auto home = getEnv("HOME")) return (std::filesystem::path(*home) / ".cache" / "lightloc").string();
  return "off";
}

// A whole number of MiB; anything else is refused by name rather than read as "no limit".
static uint64_t parseMemoryLimit(const std::optional<std::string>& v) {
  if (!v) return 0;
  const bool digits = v->size() <= 12 && std::all_of(v->begin(), v->end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || std::stoull(*v) == 0) {
    throw InputError("LIGHTLOC_MEMORY_LIMIT_MIB='" + *v + "': expected a positive whole number of MiB (e.g. 2048)");
  }
  return std::stoull(*v);
}

const Environment& environment() {
  static const Environment env = [] {
    Environment e;
    e.device = getEnv("LIGHTLOC_DEVICE").value_or("");
    e.sync_validation = isTrue(getEnv("LIGHTLOC_SYNC_VALIDATION"));
    e.validation = isTrue(getEnv("LIGHTLOC_VALIDATION")) || e.sync_validation;
    e.profile = isTrue(getEnv("LIGHTLOC_PROFILE"));
    e.pipeline_cache = getEnv("LIGHTLOC_PIPELINE_CACHE").value_or(defaultCacheDir());
    e.kernels = getEnv("LIGHTLOC_KERNELS").value_or("");
    e.lavapipe_width = getEnv("LIGHTLOC_LAVAPIPE_WIDTH").value_or("");
    e.memory_limit_mib = parseMemoryLimit(getEnv("LIGHTLOC_MEMORY_LIMIT_MIB"));
    e.huge_pages = getEnv("LIGHTLOC_HUGE_PAGES").value_or("");
    return e;
  }();
  return env;
}

}  // namespace lightloc::rt
