// Lookup of embedded shaders by name.
#include "runtime/shader_registry.h"

#include "base/error.h"

#include <string>

namespace lightloc::rt {

const EmbeddedShader& findShader(std::string_view name) {
  for (const auto& s : embeddedShaders()) {
    if (name == s.name) return s;
  }
  throw Error("no embedded shader named '" + std::string(name) + "' (is it listed in shaders/CMakeLists.txt?)");
}

}  // namespace lightloc::rt
