// Chooses and applies lavapipe's vector width (runtime/lavapipe_width.h).
#include "runtime/lavapipe_width.h"

#include "base/error.h"
#include "runtime/env.h"

#include <cstdlib>

namespace lightloc::rt {

LavapipeWidth chooseLavapipeWidth(const std::optional<std::string>& lp_native_vector_width,
                                  const std::string& lightloc_width, bool cpu_has_avx512) {
  if (lightloc_width != "" && lightloc_width != "auto" && lightloc_width != "256" && lightloc_width != "512") {
    throw InputError("LIGHTLOC_LAVAPIPE_WIDTH='" + lightloc_width + "' is not one of auto, 256, 512");
  }
  if (lp_native_vector_width && !lp_native_vector_width->empty()) {
    return {*lp_native_vector_width, "LP_NATIVE_VECTOR_WIDTH set by the user"};
  }
  if (lightloc_width == "256" || lightloc_width == "512") {
    return {lightloc_width, "LIGHTLOC_LAVAPIPE_WIDTH=" + lightloc_width};
  }
  if (cpu_has_avx512) return {"512", "auto: the CPU has AVX-512"};
  return {"", "auto: the CPU has no AVX-512"};
}

bool cpuHasAvx512() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx512f");
#else
  return false;
#endif
}

const LavapipeWidth& applyLavapipeWidth() {
  static const LavapipeWidth width = [] {
    LavapipeWidth w =
        chooseLavapipeWidth(getEnv("LP_NATIVE_VECTOR_WIDTH"), environment().lavapipe_width, cpuHasAvx512());
    // Only where the user set nothing of lavapipe's own: their LP_NATIVE_VECTOR_WIDTH stays as it is.
    if (!w.bits.empty()) setenv("LP_NATIVE_VECTOR_WIDTH", w.bits.c_str(), 0);
    return w;
  }();
  return width;
}

std::string describeLavapipeWidth() {
  const LavapipeWidth& w = applyLavapipeWidth();
  return (w.bits.empty() ? std::string("256") : w.bits) + " bits (" + w.reason + ")";
}

}  // namespace lightloc::rt
