// The SIMD width Mesa's lavapipe compiles shaders for (LP_NATIVE_VECTOR_WIDTH), chosen once per
// process before the first Vulkan instance: lavapipe reads it when it first starts, and its
// subgroup size follows (8 lanes at 256 bits, 16 at 512). docs/environment.md lists the knobs.
#pragma once

#include <optional>
#include <string>

namespace lightloc::rt {

struct LavapipeWidth {
  std::string bits;    // the LP_NATIVE_VECTOR_WIDTH in force ("" = lavapipe's own choice, 256 bits)
  std::string reason;  // why: who set it, or what the CPU offers
};

// The width for a process whose environment holds `lp_native_vector_width` (the user's own
// LP_NATIVE_VECTOR_WIDTH) and `lightloc_width` (LIGHTLOC_LAVAPIPE_WIDTH: "", "auto", "256" or
// "512") on a CPU with or without AVX-512F. The user's LP_NATIVE_VECTOR_WIDTH wins; "auto" (or
// "") takes 512 bits where the CPU has AVX-512F (measured faster for the training step and the
// encoder, README "Performance"). Throws InputError naming the variable for any other value.
LavapipeWidth chooseLavapipeWidth(const std::optional<std::string>& lp_native_vector_width,
                                  const std::string& lightloc_width, bool cpu_has_avx512);

// Whether this CPU executes AVX-512F instructions (false on other architectures).
bool cpuHasAvx512();

// Chooses the width from the process environment and sets LP_NATIVE_VECTOR_WIDTH when it picks
// one; the first call decides, later calls return the same answer. Called before every instance.
const LavapipeWidth& applyLavapipeWidth();

// "512 bits (auto: the CPU has AVX-512)": the width in force and why, for device listings and
// benchmark headers.
std::string describeLavapipeWidth();

}  // namespace lightloc::rt
