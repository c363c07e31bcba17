// Every environment variable LightLoc-VK reads, in one place (documented in docs/environment.md).
#pragma once

#include "base/env.h"

#include <optional>
#include <string>

namespace lightloc::rt {

// The environment knobs, read once per process.
struct Environment {
  std::string device;       // LIGHTLOC_DEVICE: device index or name substring ("" = best device)
  bool validation = false;  // LIGHTLOC_VALIDATION=1: Khronos validation layer + debug messenger
  bool sync_validation =
      false;             // LIGHTLOC_SYNC_VALIDATION=1: also the layer's synchronization validation (implies validation)
  bool profile = false;  // LIGHTLOC_PROFILE=1: GPU timestamps per dispatch, printed as ms and GFLOP/s
  std::string pipeline_cache;     // LIGHTLOC_PIPELINE_CACHE: directory of the on-disk pipeline cache, "off" disables
  std::string kernels;            // LIGHTLOC_KERNELS=auto|gpu|cpu: kernel family (runtime/kernel_profile.h)
  std::string lavapipe_width;     // LIGHTLOC_LAVAPIPE_WIDTH=512: sets LP_NATIVE_VECTOR_WIDTH before instance creation
  uint64_t memory_limit_mib = 0;  // LIGHTLOC_MEMORY_LIMIT_MIB: cap on LightLoc-VK's device memory (0 = none)
  std::string huge_pages;  // LIGHTLOC_HUGE_PAGES=auto|off: huge pages for host-memory devices (runtime/host_pages.h)
};

// Returns the process-wide environment (parsed on first use).
const Environment& environment();

// Reading one variable is base's (base/env.h).
using lightloc::getEnv;

}  // namespace lightloc::rt
