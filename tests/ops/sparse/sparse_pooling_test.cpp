// Pooling on sparse tensors: the stride-8 average pool of LightLoc's ground truth, global
// average / max per batch element, features at the coordinates of another map.
#include "ops/sparse/sparse_pooling.h"
#include "ops/sparse/sparse_reference.h"

#include "base/error.h"
#include "tests/ops/sparse/sparse_test_util.h"
#include "tests/support/gpu_test.h"

#include <array>
#include <cmath>
#include <cstring>
#include <map>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using lightloc::test::randomFloats;
using Cell = std::array<int32_t, 4>;

int32_t floorTo(int32_t a, int32_t d) { return (a >= 0 ? a / d : -((-a + d - 1) / d)) * d; }

class SparsePoolingTest : public GpuTest {
 protected:
  // Voxelized random frames with C random features per voxel.
  SparseTensor makeInput(CoordinateManager& m, const std::vector<uint64_t>& frames, uint64_t channels, uint64_t seed,
                         std::vector<float>& features) {
    uint64_t n = 0;
    for (uint64_t f : frames) n += f;
    auto pts = randomFloats(n * 3, seed, -6.0f, 6.0f);
    Tensor points = Tensor::fromHost(context(), "points", n, 3, pts);
    rt::Stream s(context());
    Voxelization v = m.voxelize(s, points, frames, 0.25f);
    features = randomFloats(v.map->rows() * channels, seed + 1);
    return {v.map, Tensor::fromHost(context(), "features", v.map->rows(), channels, features)};
  }
};

TEST_F(SparsePoolingTest, AveragePoolStride8IsTheMeanOverOccupiedVoxels) {
  CoordinateManager m(context());
  std::vector<float> f;
  SparseTensor in = makeInput(m, {4000, 3000}, 6, 3, f);
  rt::Stream s(context());
  SparseTensor pooled = averagePool(s, m, in, 8);
  s.submitAndWait();
  EXPECT_EQ(pooled.tensorStride(), 8);
  // CPU: one vote per occupied stride-1 voxel.
  std::map<Cell, std::pair<std::array<double, 6>, int>> cells;
  const auto& c = in.map->hostCoordinates();
  for (size_t r = 0; r < in.rows(); ++r) {
    Cell k{c[r * 4], floorTo(c[r * 4 + 1], 8), floorTo(c[r * 4 + 2], 8), floorTo(c[r * 4 + 3], 8)};
    auto& [sum, count] = cells[k];
    for (int j = 0; j < 6; ++j) sum[j] += f[r * 6 + j];
    ++count;
  }
  const auto& oc = pooled.map->hostCoordinates();
  ASSERT_EQ(pooled.rows(), cells.size());
  std::vector<float> want(pooled.rows() * 6);
  for (size_t o = 0; o < pooled.rows(); ++o) {
    const auto& [sum, count] = cells.at(Cell{oc[o * 4], oc[o * 4 + 1], oc[o * 4 + 2], oc[o * 4 + 3]});
    for (int j = 0; j < 6; ++j) want[o * 6 + j] = float(sum[j] / count);
  }
  const auto got = pooled.features.download();
  lightloc::test::expectClose(got, want, 1e-5, 1e-6, "average pool");
  rt::Stream again(context());
  SparseTensor rerun = averagePool(again, m, in, 8);
  again.submitAndWait();
  const auto got2 = rerun.features.download();
  EXPECT_EQ(std::memcmp(got.data(), got2.data(), got.size() * 4), 0) << "bit-identical rerun";
  EXPECT_THROW(averagePool(s, m, in, 1), InputError);
}

TEST_F(SparsePoolingTest, GlobalAverageAndMaxPerBatchElement) {
  CoordinateManager m(context());
  std::vector<float> f;
  SparseTensor in = makeInput(m, {500, 0, 800}, 5, 11, f);  // batch 1 is empty
  rt::Stream s(context());
  Tensor avg = globalPool(s, in, GlobalPoolMode::Average);
  Tensor mx = globalPool(s, in, GlobalPoolMode::Max);
  s.submitAndWait();
  ASSERT_EQ(avg.rows(), 3u);
  const auto& off = in.map->batchOffsets();
  std::vector<float> want_avg(15, 0.0f), want_max(15, 0.0f);
  for (size_t b = 0; b < 3; ++b) {
    for (size_t j = 0; j < 5; ++j) {
      double sum = 0.0;
      float best = -INFINITY;
      for (size_t r = off[b]; r < off[b + 1]; ++r) {
        sum += f[r * 5 + j];
        best = std::max(best, f[r * 5 + j]);
      }
      if (off[b + 1] > off[b]) {
        want_avg[b * 5 + j] = float(sum / double(off[b + 1] - off[b]));
        want_max[b * 5 + j] = best;
      }
    }
  }
  lightloc::test::expectClose(avg.download(), want_avg, 1e-5, 1e-6, "global average");
  EXPECT_EQ(mx.download(), want_max);
}

TEST_F(SparsePoolingTest, FeaturesAtCoordinatesOfAnotherMap) {
  CoordinateManager m(context());
  std::vector<float> f;
  SparseTensor in = makeInput(m, {3000}, 6, 21, f);
  rt::Stream s(context());
  SparseTensor pooled = averagePool(s, m, in, 8);
  // The encoder's stride-8 map (three stride-2 steps) has the same set in another row order.
  auto s8 = m.strided(s, m.strided(s, m.strided(s, in.map, 2), 2), 2);
  Tensor at = featuresAtCoordinates(s, pooled, *s8);
  s.submitAndWait();
  ASSERT_EQ(s8->rows(), pooled.rows());
  const auto pooled_f = pooled.features.download();
  std::map<Cell, size_t> row_of;
  const auto& pc = pooled.map->hostCoordinates();
  for (size_t r = 0; r < pooled.rows(); ++r) row_of[{pc[r * 4], pc[r * 4 + 1], pc[r * 4 + 2], pc[r * 4 + 3]}] = r;
  std::vector<float> want(s8->rows() * 6);
  const auto& qc = s8->hostCoordinates();
  for (size_t q = 0; q < s8->rows(); ++q) {
    const size_t r = row_of.at({qc[q * 4], qc[q * 4 + 1], qc[q * 4 + 2], qc[q * 4 + 3]});
    std::memcpy(&want[q * 6], &pooled_f[r * 6], 6 * 4);
  }
  EXPECT_EQ(at.download(), want);
  // Coordinates the source lacks read as zeros.
  auto query = m.fromCoordinates(s, std::vector<int32_t>{0, 8000, 0, 0, qc[0], qc[1], qc[2], qc[3]}, 8);
  Tensor some = featuresAtCoordinates(s, pooled, *query);
  s.submitAndWait();
  std::vector<float> want_some(12, 0.0f);
  std::memcpy(&want_some[6], &want[0], 6 * 4);
  EXPECT_EQ(some.download(), want_some);
}

}  // namespace
}  // namespace lightloc::ops::sparse
