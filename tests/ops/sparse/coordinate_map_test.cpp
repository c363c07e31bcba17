// Coordinate maps on the device: voxelization (first point, first-occurrence order, frames,
// range errors), exact hashing under heavy collisions, strided maps, kernel maps and the cache.
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_reference.h"

#include "base/error.h"
#include "tests/ops/sparse/sparse_test_util.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;

class CoordinateMapTest : public GpuTest {
 protected:
  // Points of `frames` frames of `per_frame` points in a cube of side `side` metres around 0,
  // many falling into shared voxels.
  static std::vector<float> randomPoints(size_t n, float side, uint64_t seed) {
    auto v = lightloc::test::randomFloats(n * 3, seed, -side / 2, side / 2);
    return v;
  }

  Voxelization voxelize(CoordinateManager& m, const std::vector<float>& pts, const std::vector<uint64_t>& frames,
                        float voxel) {
    Tensor t = Tensor::fromHost(context(), "points", pts.size() / 3, 3, pts);
    rt::Stream s(context());
    return m.voxelize(s, t, frames, voxel);
  }

  void expectMatchesReference(CoordinateManager& m, const std::vector<float>& pts, const std::vector<uint64_t>& frames,
                              float voxel) {
    Voxelization v = voxelize(m, pts, frames, voxel);
    ReferenceVoxels ref = voxelizeReference(pts, 3, frames, voxel);
    ASSERT_EQ(v.map->rows(), ref.point_rows.size());
    EXPECT_EQ(v.map->hostCoordinates(), ref.coordinates);
    EXPECT_EQ(v.map->coordinates().downloadInts(), ref.coordinates);
    EXPECT_EQ(v.point_rows.downloadInts(), ref.point_rows);
  }
};

TEST_F(CoordinateMapTest, VoxelizeKeepsFirstPointInOrderOfFirstOccurrence) {
  CoordinateManager m(context());
  // Frame 0: voxels (0,0,0), (-1,0,0), (0,0,0) again, (-1,-1,-1); frame 1 repeats (0,0,0).
  const std::vector<float> pts = {0.10f, 0.20f, 0.0f,   -0.01f, 0.0f, 0.24f, 0.24f, 0.0f, 0.1f,
                                  -0.2f, -0.3f, -0.25f, 0.0f,   0.0f, 0.0f,  0.30f, 0.0f, 0.0f};
  Voxelization v = voxelize(m, pts, {4, 2}, 0.25f);
  const std::vector<int32_t> want = {0, 0, 0, 0, 0, -1, 0, 0, 0, -1, -2, -1, 1, 0, 0, 0, 1, 1, 0, 0};
  EXPECT_EQ(v.map->hostCoordinates(), want);
  EXPECT_EQ(v.point_rows.downloadInts(), (std::vector<int32_t>{0, 1, 3, 4, 5}));
  EXPECT_EQ(v.map->batchOffsets(), (std::vector<uint64_t>{0, 3, 5}));
  EXPECT_EQ(v.map->tensorStride(), 1);
}

TEST_F(CoordinateMapTest, VoxelizeRandomFramesMatchesReference) {
  CoordinateManager m(context());
  expectMatchesReference(m, randomPoints(6000, 6.0f, 3), {2500, 0, 3500}, 0.25f);
}

TEST_F(CoordinateMapTest, VoxelizeFrameOf200kPoints) {
  CoordinateManager m(context());
  expectMatchesReference(m, randomPoints(200000, 80.0f, 5), {200000}, 0.25f);
}

TEST_F(CoordinateMapTest, VoxelizeIsDeterministic) {
  CoordinateManager m(context());
  const auto pts = randomPoints(20000, 4.0f, 9);  // ~8 points per voxel: many atomicMin races
  Voxelization a = voxelize(m, pts, {20000}, 0.25f);
  Voxelization b = voxelize(m, pts, {20000}, 0.25f);
  EXPECT_EQ(a.map->hostCoordinates(), b.map->hostCoordinates());
  EXPECT_EQ(a.point_rows.downloadInts(), b.point_rows.downloadInts());
}

TEST_F(CoordinateMapTest, VoxelizeRejectsUnpackableAndNonFinitePoints) {
  CoordinateManager m(context());
  std::vector<float> pts = {0, 0, 0, 1, 1, 1, 8192.5f, 0, 0};  // 8192.5 / 0.25 = 32770 voxels
  try {
    voxelize(m, pts, {3}, 0.25f);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point row 2"), std::string::npos) << e.what();
  }
  pts[2 * 3 + 0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(voxelize(m, pts, {3}, 0.25f), InputError);
  pts[2 * 3 + 0] = -8191.9f;  // -32767.6 -> floor -32768: still packable
  EXPECT_NO_THROW(voxelize(m, pts, {3}, 0.25f));
  EXPECT_THROW(voxelize(m, pts, {2}, 0.25f), InputError);  // sizes do not add up
  EXPECT_THROW(voxelize(m, pts, {3}, 0.0f), InputError);   // voxel size
}

TEST_F(CoordinateMapTest, HashTableExactUnderHeavyCollisions) {
  // Every key starts its probe in one of 4 slots: long chains, keys told apart only by comparison.
  CoordinateManager m(context(), HashTableOptions{2048, 3});
  expectMatchesReference(m, randomPoints(3000, 3.0f, 17), {1000, 2000}, 0.25f);
  // A table too small for the keys reports it instead of dropping coordinates.
  CoordinateManager tiny(context(), HashTableOptions{16, 0xFFFFFFFF});
  EXPECT_THROW(voxelize(tiny, randomPoints(500, 3.0f, 19), {500}, 0.25f), Error);
}

TEST_F(CoordinateMapTest, StridedMapsEqualTheDefinition) {
  CoordinateManager m(context());
  rt::Stream s(context());
  const auto coords = test::randomCoordinates(3, 9, 1, 0.3, 23);
  auto s1 = m.fromCoordinates(s, coords, 1);
  EXPECT_EQ(s1->hostCoordinates(), coords);
  auto s2 = m.strided(s, s1, 2);
  auto s4 = m.strided(s, s2, 2);
  auto s8 = m.strided(s, s4, 2);
  EXPECT_EQ(s2->tensorStride(), 2);
  EXPECT_EQ(s8->tensorStride(), 8);
  // Exact rows and order: first occurrence of the contributing input rows.
  EXPECT_EQ(s2->hostCoordinates(), stridedReference(coords, 2));
  EXPECT_EQ(s4->hostCoordinates(), stridedReference(s2->hostCoordinates(), 4));
  // As sets: floor(c / 2s) * 2s of the input, and three stride-2 steps equal one stride-8 pool.
  EXPECT_EQ(test::sortedRows(s4->hostCoordinates()), test::sortedRows(stridedReference(coords, 4)));
  EXPECT_EQ(test::sortedRows(s8->hostCoordinates()), test::sortedRows(m.strided(s, s1, 8)->hostCoordinates()));
  EXPECT_EQ(m.strided(s, s1, 2).get(), s2.get()) << "strided maps are cached";
  EXPECT_EQ(s2->batchOffsets().size(), 4u);
  EXPECT_THROW(m.fromCoordinates(s, std::vector<int32_t>{0, 1, 2, 4}, 2), InputError);
}

TEST_F(CoordinateMapTest, KernelOffsetOrderIsXFastest) {
  EXPECT_EQ(kernelOffset(3, 0), (std::array<int32_t, 3>{-1, -1, -1}));
  EXPECT_EQ(kernelOffset(3, 1), (std::array<int32_t, 3>{0, -1, -1}));
  EXPECT_EQ(kernelOffset(3, 3), (std::array<int32_t, 3>{-1, 0, -1}));
  EXPECT_EQ(kernelOffset(3, 9), (std::array<int32_t, 3>{-1, -1, 0}));
  EXPECT_EQ(kernelOffset(3, 13), (std::array<int32_t, 3>{0, 0, 0}));
  EXPECT_EQ(kernelOffset(3, 26), (std::array<int32_t, 3>{1, 1, 1}));
  EXPECT_EQ(kernelOffset(8, 9), (std::array<int32_t, 3>{1, 1, 0}));  // even kernels are not centred
  EXPECT_EQ(kernelOffset(1, 0), (std::array<int32_t, 3>{0, 0, 0}));
}

TEST_F(CoordinateMapTest, HandBuiltKernelMap) {
  CoordinateManager m(context());
  rt::Stream s(context());
  // Stride 2: origin, +x, -y, +z+x neighbours, and another batch at the same place.
  const std::vector<int32_t> coords = {0, 0, 0, 0, 0, 2, 0, 0, 0, 0, -2, 0, 0, 2, 0, 2, 1, 0, 0, 0};
  auto map = m.fromCoordinates(s, coords, 2);
  const KernelMap& km = m.kernelMap(s, map, 3, 1);
  s.submitAndWait();
  const auto nbr = km.nbr.downloadInts();
  std::vector<int32_t> origin(nbr.begin(), nbr.begin() + 27);
  std::vector<int32_t> want(27, -1);
  want[13] = 0;  // itself
  want[14] = 1;  // (+1, 0, 0) * 2
  want[10] = 2;  // (0, -1, 0) * 2
  want[23] = 3;  // (+1, 0, +1) * 2
  EXPECT_EQ(origin, want);
  EXPECT_EQ(nbr[4 * 27 + 13], 4);  // batch 1 sees only itself
  EXPECT_EQ(std::count(nbr.begin() + 4 * 27, nbr.end(), -1), 26);
}

TEST_F(CoordinateMapTest, KernelMapsMatchReferenceAndAreCached) {
  CoordinateManager m(context());
  rt::Stream s(context());
  for (int32_t stride : {1, 2}) {
    const auto coords = test::randomCoordinates(2, 6, stride, 0.35, 31 + stride);
    auto in = m.fromCoordinates(s, coords, stride);
    for (int32_t ks : {3, 1}) {
      for (int32_t conv_stride : {1, 2}) {
        SCOPED_TRACE("tensor stride " + std::to_string(stride) + " kernel " + std::to_string(ks) + " stride " +
                     std::to_string(conv_stride));
        const KernelMap& km = m.kernelMap(s, in, ks, conv_stride);
        const Tensor* transposed = conv_stride == 2 ? &m.transposed(s, km) : nullptr;
        s.submitAndWait();
        const auto& out = km.out->hostCoordinates();
        EXPECT_EQ(km.nbr.downloadInts(), neighbourTableReference(out, coords, ks, stride));
        if (transposed) {
          EXPECT_EQ(transposed->downloadInts(), neighbourTableReference(coords, out, ks, -stride));
        }
      }
    }
    const uint64_t built = m.kernelMapsBuilt();
    m.kernelMap(s, in, 3, 1);
    EXPECT_EQ(m.kernelMapsBuilt(), built) << "kernel maps are cached by (map, kernel, stride)";
  }
}

TEST_F(CoordinateMapTest, EmptyInputs) {
  CoordinateManager m(context());
  Voxelization v = voxelize(m, {}, {0, 0}, 0.25f);
  EXPECT_EQ(v.map->rows(), 0u);
  rt::Stream s(context());
  const KernelMap& km = m.kernelMap(s, v.map, 3, 2);
  s.submitAndWait();
  EXPECT_EQ(km.out->rows(), 0u);
  EXPECT_EQ(km.nbr.rows(), 0u);
}

}  // namespace
}  // namespace lightloc::ops::sparse
