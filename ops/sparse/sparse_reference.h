// CPU references of the sparse engine (hash maps on the host, double accumulation), used by the
// tests and the benchmark's checks. Coordinates are rows of (b, x, y, z), row-major int32.
#pragma once

#include <cstdint>
#include <vector>

namespace lightloc::ops::sparse {

struct ReferenceVoxels {
  std::vector<int32_t> coordinates;  // voxels x 4
  std::vector<int32_t> point_rows;   // first point of each voxel
};

// floor(p / voxel_size) per frame (frame b = batch b), first point wins, first-occurrence order;
// points are rows of `cols` floats starting with x, y, z.
ReferenceVoxels voxelizeReference(const std::vector<float>& points, uint64_t cols,
                                  const std::vector<uint64_t>& frame_sizes, float voxel_size);

// Cells floor(c / divisor) * divisor in order of first occurrence.
std::vector<int32_t> stridedReference(const std::vector<int32_t>& coordinates, int32_t divisor);

// nbr[q][k] = row in `table` of query[q] + offset_k * step, or -1 (q x S^3).
std::vector<int32_t> neighbourTableReference(const std::vector<int32_t>& query, const std::vector<int32_t>& table,
                                             int32_t kernel_size, int32_t step);

// out[o] = bias + sum_k in[nbr[o][k]] W[k]; W is (K cin) x cout, bias may be empty.
std::vector<float> convForwardReference(const std::vector<int32_t>& nbr, uint64_t volume, const std::vector<float>& in,
                                        uint64_t cin, const std::vector<float>& weights, uint64_t cout,
                                        const std::vector<float>& bias);

// dX (in_rows x cin) and dW ((K cin) x cout) of convForwardReference for dY = grad_out.
void convBackwardReference(const std::vector<int32_t>& nbr, uint64_t volume, const std::vector<float>& in,
                           uint64_t in_rows, uint64_t cin, const std::vector<float>& weights, uint64_t cout,
                           const std::vector<float>& grad_out, std::vector<float>& grad_in,
                           std::vector<float>& grad_weights);

}  // namespace lightloc::ops::sparse
