// Context::adopt end to end: a host creates its own instance and device the way a renderer does
// (only the features LightLoc-VK documents), LightLoc-VK adopts it, voxelizes a scan (the 64-bit
// hash table) and runs a sparse convolution on it (subgroup vote + shuffle at full subgroups);
// the results match the CPU references and the host's validation layer stays silent.
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_reference.h"

#include "runtime/context.h"
#include "runtime/stream.h"
#include "tests/ops/sparse/sparse_test_util.h"
#include "tests/support/gpu_test.h"
#include "tests/support/host_device.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::randomFloats;

// A LiDAR-like scan: a ring of points around the sensor at 2-6 m plus a ground plane.
std::vector<float> syntheticScan(size_t n, uint64_t seed) {
  const auto u = randomFloats(n * 3, seed, 0.0f, 1.0f);
  std::vector<float> pts(n * 3);
  for (size_t i = 0; i < n; ++i) {
    const float a = 6.2831853f * u[3 * i], r = 2.0f + 4.0f * u[3 * i + 1];
    pts[3 * i] = r * std::cos(a);
    pts[3 * i + 1] = r * std::sin(a);
    pts[3 * i + 2] = (i % 3 == 0) ? -1.7f : -1.7f + 3.0f * u[3 * i + 2];
  }
  return pts;
}

TEST(AdoptedDeviceTest, VoxelizesAndConvolvesAScan) {
  rt::HostEnabledFeatures enable;
  enable.shader_int64 = true;
  enable.buffer_int64_atomics = true;
  enable.subgroup_size_control = true;
  enable.compute_full_subgroups = true;
  lightloc::test::HostDevice host(VK_API_VERSION_1_3, enable);
  {
    rt::ContextOptions options = rt::ContextOptions::fromEnvironment();
    options.pipeline_cache = "off";
    auto ctx = rt::Context::adopt(host.external(), options);
    CoordinateManager m(*ctx);
    const std::vector<float> pts = syntheticScan(3000, 11);
    const std::vector<uint64_t> frames = {pts.size() / 3};
    const float voxel = 0.5f;
    Tensor points = Tensor::fromHost(*ctx, "points", pts.size() / 3, 3, pts);
    rt::Stream s(*ctx);
    Voxelization v = m.voxelize(s, points, frames, voxel);
    const ReferenceVoxels ref = voxelizeReference(pts, 3, frames, voxel);
    ASSERT_EQ(v.map->rows(), ref.point_rows.size());
    EXPECT_EQ(v.map->hostCoordinates(), ref.coordinates);
    EXPECT_EQ(v.point_rows.downloadInts(), ref.point_rows);

    const uint32_t cin = 4, cout = 8;
    SparseTensor in;
    in.map = v.map;
    const auto x = randomFloats(in.rows() * cin, 3);
    in.features = Tensor::fromHost(*ctx, "x", in.rows(), cin, x);
    const SparseConvSpec spec{cin, cout, 3, 2};
    const auto w = randomFloats(uint64_t(spec.volume()) * cin * cout, 4, -0.5f, 0.5f);
    const auto b = randomFloats(cout, 5);
    Tensor weights = Tensor::fromHost(*ctx, "W", uint64_t(spec.volume()) * cin, cout, w);
    Tensor bias = Tensor::fromHost(*ctx, "b", 1, cout, b);
    rt::Stream s2(*ctx);
    SparseTensor out = sparseConvForward(s2, m, in, spec, weights, &bias, false);
    s2.submitAndWait();
    const auto& out_coords = out.map->hostCoordinates();
    const auto want = test::denseConvReference(ref.coordinates, x, 1, cin, out_coords, w, cout, b, 3);
    lightloc::test::expectClose(out.features.download(), want, 1e-4, 1e-4, "sparse conv on the adopted device");
  }
  EXPECT_EQ(vkDeviceWaitIdle(host.device()), VK_SUCCESS);
  EXPECT_EQ(host.validationMessages(), 0u) << "the host's validation layer reported LightLoc-VK's use of its device";
}

}  // namespace
}  // namespace lightloc::ops::sparse
