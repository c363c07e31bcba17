// Reading the process environment (the LIGHTLOC_* knobs themselves are parsed in runtime/env.h and
// listed in docs/environment.md).
#pragma once

#include <optional>
#include <string>

namespace lightloc {

// Reads an environment variable; nullopt when unset or empty.
std::optional<std::string> getEnv(const char* name);

}  // namespace lightloc
