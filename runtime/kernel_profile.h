// Which kernel family a device runs and the tile table of the GPU family, chosen per device by
// its type and vendor (LIGHTLOC_KERNELS overrides the family). The subgroup family is tuned for
// lavapipe (texel loads, subgroupShuffle, no shared memory); the tiled family is the classic
// GPU design (shared-memory tiles, many threads per workgroup, split-K reductions).
#pragma once

#include "runtime/device_info.h"

#include <cstdint>
#include <string>

namespace lightloc::rt {

class Context;

// Kernel family of an operator call: Auto follows the device's profile.
enum class KernelFamily { Auto, Subgroup, Tiled };

// Shared-memory GEMM tile: BM x BN outputs per workgroup, BK of the reduction per shared-memory
// step, TM x TN outputs per thread; (BM / TM) x (BN / TN) threads.
struct GemmTile {
  uint32_t bm = 0, bn = 0, bk = 0, tm = 0, tn = 0;
  uint32_t threads() const { return tn && tm ? (bm / tm) * (bn / tn) : 0; }
  // Bytes of shared memory the tile stages (one A and one B slab of BK rows).
  uint32_t sharedBytes() const { return (bm + bn) * bk * 4; }
};

// Sparse-convolution tile of the tiled family: `rows` output rows (8-16, independent of the
// subgroup size) x `cols4` vec4s of output channels per workgroup, each thread owning one vec4
// over `rows_per_thread` rows; the gathered input is staged `chunk4` vec4s of channels at a time.
struct SparseConvTile {
  uint32_t rows = 0, cols4 = 0, rows_per_thread = 0, chunk4 = 0;
  uint32_t threads() const { return rows_per_thread ? cols4 * rows / rows_per_thread : 0; }
};

struct KernelProfile {
  KernelFamily family = KernelFamily::Subgroup;  // never Auto
  std::string name;  // row of the tile table: "cpu", "nvidia", "amd", "intel", "mobile", "gpu"
  GemmTile gemm;     // tiled family: the GEMM tile
  // Split-K: the reduction is split until about this many workgroups are in flight (a few per
  // compute unit), into at most `max_splits` slices summed in a fixed order.
  uint32_t split_target_groups = 0;
  uint32_t max_splits = 0;
  SparseConvTile sparse;  // tiled family: the sparse-convolution tile
};

// The profile for `device`; `request` is "auto" (or ""), "gpu" (tiled) or "cpu" (subgroup), as in
// LIGHTLOC_KERNELS. Auto picks the subgroup family on CPU devices and the tiled one elsewhere.
// Throws InputError on any other request.
KernelProfile kernelProfile(const DeviceDescription& device, const std::string& request);

// The profile of the context's device under its options (ContextOptions::kernels).
KernelProfile kernelProfile(const Context& context);

// `requested` resolved against the context's profile (Auto -> the profile's family).
KernelFamily resolveKernelFamily(const Context& context, KernelFamily requested);

// "subgroup" or "tiled" (Auto: "auto"), for messages and benchmark tables.
const char* kernelFamilyName(KernelFamily family);

}  // namespace lightloc::rt
