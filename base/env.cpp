// getenv behind one function, so that every knob is found by one search.
#include "base/env.h"

#include <cstdlib>

namespace lightloc {

std::optional<std::string> getEnv(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return std::nullopt;
  return std::string(v);
}

}  // namespace lightloc
