// Random grids and the dense reference convolution.
#include "tests/ops/sparse/sparse_test_util.h"

#include <algorithm>
#include <array>
#include <map>
#include <random>

namespace lightloc::ops::sparse::test {

namespace {

using Cell = std::array<int32_t, 4>;

// A dense voxel array over the bounding box of some coordinates (plus a margin of one cell).
struct DenseGrid {
  Cell lo{}, hi{};
  std::vector<int32_t> row;  // -1 where empty

  explicit DenseGrid(const std::vector<int32_t>& coords) {
    lo = {0, 1 << 30, 1 << 30, 1 << 30};
    hi = {0, -(1 << 30), -(1 << 30), -(1 << 30)};
    for (size_t r = 0; r * 4 < coords.size(); ++r) {
      for (int a = 0; a < 4; ++a) {
        lo[a] = std::min(lo[a], coords[r * 4 + a]);
        hi[a] = std::max(hi[a], coords[r * 4 + a]);
      }
    }
    row.assign(size(), -1);
    for (size_t r = 0; r * 4 < coords.size(); ++r) {
      row[index({coords[r * 4], coords[r * 4 + 1], coords[r * 4 + 2], coords[r * 4 + 3]})] = int32_t(r);
    }
  }
  size_t extent(int a) const { return size_t(hi[a] - lo[a] + 1); }
  size_t size() const { return coordsEmpty() ? 0 : extent(0) * extent(1) * extent(2) * extent(3); }
  bool coordsEmpty() const { return hi[1] < lo[1]; }
  size_t index(const Cell& c) const {
    return ((size_t(c[0] - lo[0]) * extent(1) + size_t(c[1] - lo[1])) * extent(2) + size_t(c[2] - lo[2])) * extent(3) +
           size_t(c[3] - lo[3]);
  }
  int32_t at(const Cell& c) const {
    for (int a = 0; a < 4; ++a) {
      if (c[a] < lo[a] || c[a] > hi[a]) return -1;
    }
    return row[index(c)];
  }
};

template <typename Visit>
void forEachTap(const std::vector<int32_t>& in_coords, int32_t s_in, const std::vector<int32_t>& out_coords,
                int32_t kernel_size, Visit visit) {
  const DenseGrid grid(in_coords);
  const int32_t r = kernel_size == 3 ? 1 : 0;
  for (size_t o = 0; o * 4 < out_coords.size(); ++o) {
    for (int32_t dz = -r; dz <= r; ++dz) {
      for (int32_t dy = -r; dy <= r; ++dy) {
        for (int32_t dx = -r; dx <= r; ++dx) {
          const Cell c{out_coords[o * 4], out_coords[o * 4 + 1] + dx * s_in, out_coords[o * 4 + 2] + dy * s_in,
                       out_coords[o * 4 + 3] + dz * s_in};
          const int32_t i = grid.at(c);
          if (i < 0) continue;
          const size_t k = kernel_size == 3 ? size_t((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)) : 0;
          visit(o, size_t(i), k);
        }
      }
    }
  }
}

}  // namespace

std::vector<int32_t> randomCoordinates(uint32_t batches, int32_t extent, int32_t stride, double occupancy,
                                       uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution keep(occupancy);
  std::vector<Cell> cells;
  for (uint32_t b = 0; b < batches; ++b) {
    for (int32_t z = -extent; z < extent; ++z) {
      for (int32_t y = -extent; y < extent; ++y) {
        for (int32_t x = -extent; x < extent; ++x) {
          if (keep(rng)) cells.push_back({int32_t(b), x * stride, y * stride, z * stride});
        }
      }
    }
  }
  std::shuffle(cells.begin(), cells.end(), rng);
  // Keep rows grouped by batch (as the builders produce them) while shuffling within a batch.
  std::stable_sort(cells.begin(), cells.end(), [](const Cell& a, const Cell& b) { return a[0] < b[0]; });
  std::vector<int32_t> out;
  for (const Cell& c : cells) out.insert(out.end(), c.begin(), c.end());
  return out;
}

std::vector<int32_t> sortedRows(const std::vector<int32_t>& coordinates) {
  std::vector<Cell> cells(coordinates.size() / 4);
  for (size_t r = 0; r < cells.size(); ++r) {
    cells[r] = {coordinates[r * 4], coordinates[r * 4 + 1], coordinates[r * 4 + 2], coordinates[r * 4 + 3]};
  }
  std::sort(cells.begin(), cells.end());
  std::vector<int32_t> out;
  for (const Cell& c : cells) out.insert(out.end(), c.begin(), c.end());
  return out;
}

std::vector<float> denseConvReference(const std::vector<int32_t>& in_coords, const std::vector<float>& in, int32_t s_in,
                                      uint64_t cin, const std::vector<int32_t>& out_coords,
                                      const std::vector<float>& weights, uint64_t cout, const std::vector<float>& bias,
                                      int32_t kernel_size) {
  const size_t rows = out_coords.size() / 4;
  std::vector<double> acc(rows * cout, 0.0);
  for (size_t o = 0; o < rows; ++o) {
    for (size_t j = 0; j < cout && !bias.empty(); ++j) acc[o * cout + j] = bias[j];
  }
  forEachTap(in_coords, s_in, out_coords, kernel_size, [&](size_t o, size_t i, size_t k) {
    for (size_t c = 0; c < cin; ++c) {
      for (size_t j = 0; j < cout; ++j) {
        acc[o * cout + j] += double(in[i * cin + c]) * weights[(k * cin + c) * cout + j];
      }
    }
  });
  return std::vector<float>(acc.begin(), acc.end());
}

void denseConvBackwardReference(const std::vector<int32_t>& in_coords, const std::vector<float>& in, int32_t s_in,
                                uint64_t cin, const std::vector<int32_t>& out_coords, const std::vector<float>& weights,
                                uint64_t cout, const std::vector<float>& grad_out, int32_t kernel_size,
                                std::vector<float>& grad_in, std::vector<float>& grad_weights) {
  const size_t volume = size_t(kernel_size) * kernel_size * kernel_size;
  std::vector<double> gi(in.size(), 0.0), gw(volume * cin * cout, 0.0);
  forEachTap(in_coords, s_in, out_coords, kernel_size, [&](size_t o, size_t i, size_t k) {
    for (size_t c = 0; c < cin; ++c) {
      for (size_t j = 0; j < cout; ++j) {
        gi[i * cin + c] += double(grad_out[o * cout + j]) * weights[(k * cin + c) * cout + j];
        gw[(k * cin + c) * cout + j] += double(in[i * cin + c]) * grad_out[o * cout + j];
      }
    }
  });
  grad_in.assign(gi.begin(), gi.end());
  grad_weights.assign(gw.begin(), gw.end());
}

}  // namespace lightloc::ops::sparse::test
