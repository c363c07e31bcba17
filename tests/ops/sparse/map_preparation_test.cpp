// CoordinateManager::prepare: the maps and kernel maps of a plan, built in two submits, equal the
// ones built on demand (rows, order, batch offsets, neighbour tables, mask order, transposes); the
// device tiling path equals the host one; errors and empty inputs as voxelize().
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_reference.h"

#include "base/error.h"
#include "runtime/context.h"
#include "tests/support/gpu_test.h"

#include <gmock/gmock.h>

#include <map>
#include <random>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using ::testing::HasSubstr;

// The encoder's plan (model::Encoder::mapPlan) with the backward's transposes.
MapPlan encoderPlan() {
  MapPlan plan;
  plan.kernel_maps = {{1, 3, 1}, {1, 3, 2}, {2, 3, 2}, {4, 3, 2}, {8, 3, 1}, {8, 3, 1}};
  plan.tensor_strides = {8};
  plan.transposed = true;
  return plan;
}

class MapPreparationTest : public GpuTest {
 protected:
  Tensor points(const std::vector<float>& xyz) { return Tensor::fromHost(context(), "points", xyz.size() / 3, 3, xyz); }

  // Builds the plan's maps on demand in `m` (the path prepare() replaces) and returns them by stride.
  std::map<int32_t, std::shared_ptr<const CoordinateMap>> onDemand(CoordinateManager& m, rt::Stream& s,
                                                                   const Tensor& pts,
                                                                   const std::vector<uint64_t>& frames,
                                                                   const MapPlan& plan) {
    Voxelization v = m.voxelize(s, pts, frames, 0.25f);
    std::map<int32_t, std::shared_ptr<const CoordinateMap>> maps{{1, v.map}};
    for (int32_t st = 2; st <= 8; st *= 2) maps[st] = m.strided(s, maps[st / 2], 2);
    for (const KernelMapKey& k : plan.kernel_maps) {
      const KernelMap& km = m.kernelMap(s, maps.at(k.tensor_stride), k.kernel_size, k.stride);
      if (plan.transposed && k.stride == 2) m.transposed(s, km);
    }
    s.submitAndWait();
    return maps;
  }
};

void expectSameTables(const KernelMap& got, const KernelMap& want, bool transposed) {
  EXPECT_EQ(got.nbr.downloadInts(), want.nbr.downloadInts());
  EXPECT_EQ(got.tiled.order.downloadInts(), want.tiled.order.downloadInts());
  EXPECT_EQ(got.tiled.nbr.downloadInts(), want.tiled.nbr.downloadInts());
  EXPECT_EQ(got.out->hostCoordinates(), want.out->hostCoordinates());
  if (transposed) {
    ASSERT_TRUE(got.nbr_transposed.defined());
    EXPECT_EQ(got.nbr_transposed.downloadInts(), want.nbr_transposed.downloadInts());
    EXPECT_EQ(got.tiled_transposed.order.downloadInts(), want.tiled_transposed.order.downloadInts());
    EXPECT_EQ(got.tiled_transposed.nbr.downloadInts(), want.tiled_transposed.nbr.downloadInts());
  }
}

TEST_F(MapPreparationTest, PreparedMapsEqualOnDemandMapsInTwoSubmits) {
  // Empty frames in the middle and at the end, a one-point frame, many points per voxel.
  const std::vector<uint64_t> frames{900, 0, 1500, 1, 0};
  const Tensor pts = points(lightloc::test::randomFloats(2401 * 3, 41, -3.0f, 3.0f));
  const MapPlan plan = encoderPlan();
  rt::Stream s(context());
  CoordinateManager reference(context());
  const auto want = onDemand(reference, s, pts, frames, plan);

  CoordinateManager m(context());
  const uint64_t before = context().submits();
  Voxelization v = m.prepare(s, pts, frames, 0.25f, plan);
  EXPECT_EQ(context().submits() - before, 2u) << "every map of the plan in two submits";
  const uint64_t built = m.kernelMapsBuilt();
  EXPECT_EQ(built, 5u);  // the repeated stride-8 key is built once

  // What the encoder asks for next is cached: no build, no submit.
  std::map<int32_t, std::shared_ptr<const CoordinateMap>> got{{1, v.map}};
  for (int32_t st = 2; st <= 8; st *= 2) got[st] = m.strided(s, got[st / 2], 2);
  EXPECT_EQ(m.strided(s, v.map, 8).get(), got[8].get()) << "the pooling map is the encoder's own";
  for (const KernelMapKey& k : plan.kernel_maps) {
    const KernelMap& km = m.kernelMap(s, got.at(k.tensor_stride), k.kernel_size, k.stride);
    if (k.stride == 2) m.transposed(s, km);
  }
  EXPECT_EQ(m.kernelMapsBuilt(), built);
  EXPECT_EQ(context().submits() - before, 2u) << "the cached maps cost no submit";
  s.submitAndWait();  // device-side mask orders (on devices whose memory the host cannot map)

  const ReferenceVoxels ref =
      voxelizeReference(lightloc::test::randomFloats(2401 * 3, 41, -3.0f, 3.0f), 3, frames, 0.25f);
  EXPECT_EQ(v.map->hostCoordinates(), ref.coordinates);
  EXPECT_EQ(v.point_rows.downloadInts(), ref.point_rows);
  for (const auto& [stride, map] : want) {
    SCOPED_TRACE("stride " + std::to_string(stride));
    EXPECT_EQ(got.at(stride)->tensorStride(), stride);
    EXPECT_EQ(got.at(stride)->hostCoordinates(), map->hostCoordinates());
    EXPECT_EQ(got.at(stride)->batchOffsets(), map->batchOffsets());
    EXPECT_EQ(got.at(stride)->batches(), map->batches());
  }
  for (const KernelMapKey& k : plan.kernel_maps) {
    SCOPED_TRACE("kernel map at stride " + std::to_string(k.tensor_stride) + " s" + std::to_string(k.stride));
    expectSameTables(m.kernelMap(s, got.at(k.tensor_stride), k.kernel_size, k.stride),
                     reference.kernelMap(s, want.at(k.tensor_stride), k.kernel_size, k.stride), k.stride == 2);
  }
}

TEST_F(MapPreparationTest, RerunsAreBitIdentical) {
  const Tensor pts = points(lightloc::test::randomFloats(5000 * 3, 43, -6.0f, 6.0f));
  const std::vector<uint64_t> frames{2000, 3000};
  std::vector<std::vector<int32_t>> runs;
  for (int run = 0; run < 2; ++run) {
    CoordinateManager m(context());
    rt::Stream s(context());
    Voxelization v = m.prepare(s, pts, frames, 0.25f, encoderPlan());
    s.submitAndWait();
    const KernelMap& km = m.kernelMap(s, v.map, 3, 2);
    std::vector<int32_t> all = km.tiled.nbr.downloadInts();
    const std::vector<int32_t> t = km.tiled_transposed.nbr.downloadInts();
    all.insert(all.end(), t.begin(), t.end());
    runs.push_back(all);
  }
  EXPECT_EQ(runs[0], runs[1]);
}

TEST_F(MapPreparationTest, ErrorsNameThePointAndThePlan) {
  std::vector<float> xyz = lightloc::test::randomFloats(20 * 3, 47, -2.0f, 2.0f);
  xyz[7 * 3 + 1] = 1.0e6f;  // voxel index 4e6: not packable
  CoordinateManager m(context());
  rt::Stream s(context());
  try {
    m.prepare(s, points(xyz), std::vector<uint64_t>{20}, 0.25f, encoderPlan());
    FAIL() << "an unpackable point was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("point row 7"));
  }
  const Tensor fine = points(lightloc::test::randomFloats(20 * 3, 53, -2.0f, 2.0f));
  MapPlan bad;
  bad.kernel_maps = {{1, 3, 3}};
  EXPECT_THROW(m.prepare(s, fine, std::vector<uint64_t>{20}, 0.25f, bad), InputError);
  bad.kernel_maps = {{0, 3, 1}};
  EXPECT_THROW(m.prepare(s, fine, std::vector<uint64_t>{20}, 0.25f, bad), InputError);
  EXPECT_THROW(m.prepare(s, fine, std::vector<uint64_t>{19}, 0.25f, encoderPlan()), InputError);
}

TEST_F(MapPreparationTest, EmptyAndOnePointInputs) {
  for (uint64_t n : {0, 1}) {
    SCOPED_TRACE(std::to_string(n) + " points");
    CoordinateManager m(context());
    rt::Stream s(context());
    const std::vector<float> xyz(3 * n, 0.4f);
    Voxelization v = m.prepare(s, Tensor::fromHost(context(), "points", n, 3, xyz), std::vector<uint64_t>{n, 0}, 0.25f,
                               encoderPlan());
    s.submitAndWait();
    EXPECT_EQ(v.map->rows(), n);
    EXPECT_EQ(v.map->batches(), n);
    const KernelMap& km = m.kernelMap(s, m.strided(s, v.map, 8), 3, 1);
    EXPECT_EQ(km.out->rows(), n);
    if (n == 1) {
      std::vector<int32_t> want(27, -1);
      want[13] = 0;
      EXPECT_EQ(km.nbr.downloadInts(), want);
      EXPECT_EQ(v.map->hostCoordinates(), (std::vector<int32_t>{0, 1, 1, 1}));
    }
  }
}

TEST_F(MapPreparationTest, DeviceTilingEqualsHostTilingPastTheWorkgroupLimit) {
  // 600,000 rows of 7 texels: the permutation needs over 65,535 workgroups of 64.
  for (uint64_t rows : {uint64_t{1}, uint64_t{37}, uint64_t{600000}}) {
    SCOPED_TRACE(std::to_string(rows) + " rows");
    std::mt19937_64 rng(59 + rows);
    std::uniform_int_distribution<int32_t> value(-1, 1000);
    std::vector<int32_t> table(rows * 27);
    for (int32_t& t : table) t = value(rng) % 3 == 0 ? -1 : value(rng);
    Tensor nbr(context(), "nbr", rows, 27, DType::I32);
    nbr.uploadInts(table);
    rt::Stream s(context());
    const Tensor masks = recordNeighbourMasks(s, nbr, "nbr");
    s.submitAndWait();
    const std::vector<int32_t> host_masks = masks.downloadInts();
    for (uint64_t r = 0; r < std::min<uint64_t>(rows, 64); ++r) {
      uint32_t want = 0;
      for (int k = 0; k < 27; ++k) want |= uint32_t(table[r * 27 + k] >= 0) << k;
      ASSERT_EQ(static_cast<uint32_t>(host_masks[r]), want) << "row " << r;
    }
    const TiledTable device = tileByMasks(s, nbr, host_masks, "nbr");
    s.submitAndWait();
    const TiledTable host = tileOnHost(nbr, "nbr");
    EXPECT_EQ(device.order.downloadInts(), host.order.downloadInts());
    EXPECT_EQ(device.nbr.downloadInts(), host.nbr.downloadInts());
  }
}

}  // namespace
}  // namespace lightloc::ops::sparse
