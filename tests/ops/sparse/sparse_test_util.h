// Helpers of the sparse-engine tests: random sparse grids and an independent dense reference of
// the MinkowskiEngine convolution (dense voxel arrays, no hash maps, no kernel-offset helper).
#pragma once

#include <cstdint>
#include <vector>

namespace lightloc::ops::sparse::test {

// Random distinct coordinates (b, x, y, z), x, y, z multiples of `stride` in [-extent, extent)
// (in units of stride), each cell occupied with probability `occupancy`, rows shuffled.
std::vector<int32_t> randomCoordinates(uint32_t batches, int32_t extent, int32_t stride, double occupancy,
                                       uint64_t seed);

// The output coordinates of a stride-2 conv by definition: the set {floor(c / 2s) * 2s}, as a
// sorted list of rows (for set comparison).
std::vector<int32_t> sortedRows(const std::vector<int32_t>& coordinates);

// Dense reference: for each output coordinate o, bias + sum over (dx, dy, dz) in {-1, 0, 1}^3
// (or {0} for kernel size 1) of in[o + d * s_in] W[(dx+1) + 3 (dy+1) + 9 (dz+1)].
std::vector<float> denseConvReference(const std::vector<int32_t>& in_coords, const std::vector<float>& in, int32_t s_in,
                                      uint64_t cin, const std::vector<int32_t>& out_coords,
                                      const std::vector<float>& weights, uint64_t cout, const std::vector<float>& bias,
                                      int32_t kernel_size);

// The adjoint of denseConvReference: dX and dW for dY.
void denseConvBackwardReference(const std::vector<int32_t>& in_coords, const std::vector<float>& in, int32_t s_in,
                                uint64_t cin, const std::vector<int32_t>& out_coords, const std::vector<float>& weights,
                                uint64_t cout, const std::vector<float>& grad_out, int32_t kernel_size,
                                std::vector<float>& grad_in, std::vector<float>& grad_weights);

}  // namespace lightloc::ops::sparse::test
