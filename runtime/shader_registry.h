// The SPIR-V of every shader variant, compiled at build time and embedded in the library
// (cmake/Shaders.cmake generates the table).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace lightloc::rt {

struct EmbeddedShader {
  const char* name;
  const uint32_t* code;
  size_t words;
};

// All embedded shaders (generated).
const std::vector<EmbeddedShader>& embeddedShaders();

// The shader called `name`; throws Error when there is none (a build problem, not user input).
const EmbeddedShader& findShader(std::string_view name);

}  // namespace lightloc::rt
