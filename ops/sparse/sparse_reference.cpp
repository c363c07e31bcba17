// Host references: std::unordered_map keyed by the exact coordinate tuple.
#include "ops/sparse/sparse_reference.h"

#include "ops/sparse/kernel_map.h"

#include <array>
#include <cmath>
#include <map>
#include <unordered_map>

namespace lightloc::ops::sparse {

namespace {

using Key = std::array<int32_t, 4>;

struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int32_t v : k) h = (h ^ uint32_t(v)) * 1099511628211ull;
    return h;
  }
};

using Index = std::unordered_map<Key, int32_t, KeyHash>;

int32_t floorDiv(int32_t a, int32_t d) { return a >= 0 ? a / d : -((-a + d - 1) / d); }

Index indexOf(const std::vector<int32_t>& coords) {
  Index index;
  for (size_t r = 0; r * 4 < coords.size(); ++r) {
    index.emplace(Key{coords[r * 4], coords[r * 4 + 1], coords[r * 4 + 2], coords[r * 4 + 3]}, int32_t(r));
  }
  return index;
}

}  // namespace

ReferenceVoxels voxelizeReference(const std::vector<float>& points, uint64_t cols,
                                  const std::vector<uint64_t>& frame_sizes, float voxel_size) {
  ReferenceVoxels out;
  Index seen;
  uint64_t row = 0;
  for (size_t b = 0; b < frame_sizes.size(); ++b) {
    for (uint64_t i = 0; i < frame_sizes[b]; ++i, ++row) {
      Key k{int32_t(b), 0, 0, 0};
      for (int a = 0; a < 3; ++a) k[a + 1] = int32_t(std::floor(points[row * cols + a] / voxel_size));
      if (seen.emplace(k, int32_t(out.point_rows.size())).second) {
        out.coordinates.insert(out.coordinates.end(), k.begin(), k.end());
        out.point_rows.push_back(int32_t(row));
      }
    }
  }
  return out;
}

std::vector<int32_t> stridedReference(const std::vector<int32_t>& coordinates, int32_t divisor) {
  std::vector<int32_t> out;
  Index seen;
  for (size_t r = 0; r * 4 < coordinates.size(); ++r) {
    Key k{coordinates[r * 4], 0, 0, 0};
    for (int a = 1; a < 4; ++a) k[a] = floorDiv(coordinates[r * 4 + a], divisor) * divisor;
    if (seen.emplace(k, 0).second) out.insert(out.end(), k.begin(), k.end());
  }
  return out;
}

std::vector<int32_t> neighbourTableReference(const std::vector<int32_t>& query, const std::vector<int32_t>& table,
                                             int32_t kernel_size, int32_t step) {
  const Index index = indexOf(table);
  const int32_t volume = kernel_size * kernel_size * kernel_size;
  const size_t rows = query.size() / 4;
  std::vector<int32_t> nbr(rows * volume, -1);
  for (size_t q = 0; q < rows; ++q) {
    for (int32_t k = 0; k < volume; ++k) {
      const auto off = kernelOffset(kernel_size, k);
      Key key{query[q * 4], query[q * 4 + 1] + off[0] * step, query[q * 4 + 2] + off[1] * step,
              query[q * 4 + 3] + off[2] * step};
      if (auto it = index.find(key); it != index.end()) nbr[q * volume + k] = it->second;
    }
  }
  return nbr;
}

std::vector<float> convForwardReference(const std::vector<int32_t>& nbr, uint64_t volume, const std::vector<float>& in,
                                        uint64_t cin, const std::vector<float>& weights, uint64_t cout,
                                        const std::vector<float>& bias) {
  const uint64_t rows = nbr.size() / volume;
  std::vector<float> out(rows * cout);
  std::vector<double> acc(cout);
  for (uint64_t o = 0; o < rows; ++o) {
    for (uint64_t j = 0; j < cout; ++j) acc[j] = bias.empty() ? 0.0 : bias[j];
    for (uint64_t k = 0; k < volume; ++k) {
      const int32_t i = nbr[o * volume + k];
      if (i < 0) continue;
      for (uint64_t c = 0; c < cin; ++c) {
        const double x = in[uint64_t(i) * cin + c];
        const float* w = &weights[(k * cin + c) * cout];
        for (uint64_t j = 0; j < cout; ++j) acc[j] += x * w[j];
      }
    }
    for (uint64_t j = 0; j < cout; ++j) out[o * cout + j] = float(acc[j]);
  }
  return out;
}

void convBackwardReference(const std::vector<int32_t>& nbr, uint64_t volume, const std::vector<float>& in,
                           uint64_t in_rows, uint64_t cin, const std::vector<float>& weights, uint64_t cout,
                           const std::vector<float>& grad_out, std::vector<float>& grad_in,
                           std::vector<float>& grad_weights) {
  const uint64_t rows = nbr.size() / volume;
  std::vector<double> gi(in_rows * cin, 0.0), gw(volume * cin * cout, 0.0);
  for (uint64_t o = 0; o < rows; ++o) {
    for (uint64_t k = 0; k < volume; ++k) {
      const int32_t i = nbr[o * volume + k];
      if (i < 0) continue;
      for (uint64_t c = 0; c < cin; ++c) {
        const double x = in[uint64_t(i) * cin + c];
        double g = 0.0;
        for (uint64_t j = 0; j < cout; ++j) {
          const double dy = grad_out[o * cout + j];
          g += dy * weights[(k * cin + c) * cout + j];
          gw[(k * cin + c) * cout + j] += x * dy;
        }
        gi[uint64_t(i) * cin + c] += g;
      }
    }
  }
  grad_in.assign(gi.begin(), gi.end());
  grad_weights.assign(gw.begin(), gw.end());
}

}  // namespace lightloc::ops::sparse
