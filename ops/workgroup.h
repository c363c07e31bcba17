// The workgroup size of the one-dimensional kernels (elementwise, reductions, sparse bookkeeping).
#pragma once

#include <cstdint>

namespace lightloc::ops {

// Passed as specialization constant 0 (`local_size_x_id = 0`) by every one-dimensional launcher; 64
// invocations is a whole number of subgroups on every device LightLoc accepts (8 to 64 lanes).
inline constexpr uint32_t kWorkgroup = 64;

}  // namespace lightloc::ops
