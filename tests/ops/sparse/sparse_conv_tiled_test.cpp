// The tiled sparse convolution (shaders/sparse_conv_tiled.comp) on lavapipe: the implicit GEMM on
// random kernel maps against the double-precision reference (awkward channel counts, empty and
// single rows, several tiles, mirrored and mask-ordered maps, chunked bindings, more than 65,535
// workgroups), whole layers forward and backward against the dense convolution, determinism, and
// the device-limit check.
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_reference.h"

#include "base/error.h"
#include "tests/ops/sparse/sparse_test_util.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <string>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using lightloc::test::randomFloats;

struct MapCase {
  uint64_t rows, in_rows;
  uint32_t cin, cout, volume;
};

// Rows x volume neighbours in [0, in_rows) or -1; every fifth row has none (an all-skip tile).
std::vector<int32_t> randomMap(const MapCase& c, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int32_t> nbr(c.rows * c.volume, -1);
  for (uint64_t r = 0; r < c.rows; ++r) {
    if (r % 5 == 4 || c.in_rows == 0) continue;
    for (uint32_t k = 0; k < c.volume; ++k) {
      if (rng() % 3 != 0) nbr[r * c.volume + k] = int32_t(rng() % c.in_rows);
    }
  }
  return nbr;
}

SparseConvOptions tiled(rt::SparseConvTile tile) {
  SparseConvOptions o;
  o.kernel = rt::KernelFamily::Tiled;
  o.tile = tile;
  return o;
}

const rt::SparseConvTile kTiles[] = {{8, 8, 4, 4}, {16, 16, 4, 4}, {12, 4, 3, 2}, {16, 16, 2, 1}, {8, 1, 8, 1}};

struct Epilogue {
  bool mirror = false, ordered = false, relu = false, accumulate = false;
};

class SparseConvTiledTest : public GpuTest {
 protected:
  // Runs the implicit GEMM on a random map and compares with convForwardReference.
  void check(const MapCase& c, const SparseConvOptions& o, Epilogue e = {}) {
    SCOPED_TRACE(std::to_string(c.rows) + " rows, " + std::to_string(c.in_rows) + " inputs, " + std::to_string(c.cin) +
                 "->" + std::to_string(c.cout) + " x" + std::to_string(c.volume) + ", tile " +
                 std::to_string(o.tile.rows) + "x" + std::to_string(o.tile.cols4) + "/" +
                 std::to_string(o.tile.rows_per_thread) + (e.mirror ? " mirror" : "") + (e.ordered ? " ordered" : "") +
                 (e.relu ? " relu" : "") + (e.accumulate ? " acc" : ""));
    auto& ctx = context();
    const std::vector<int32_t> nbr = randomMap(c, 3 + c.rows + c.cin);
    const auto x = randomFloats(c.in_rows * c.cin, 5), w = randomFloats(uint64_t(c.volume) * c.cin * c.cout, 6);
    const auto b = randomFloats(c.cout, 7), old = randomFloats(c.rows * c.cout, 8);
    std::vector<int32_t> order(c.rows);
    std::iota(order.begin(), order.end(), 0);
    if (e.ordered) std::shuffle(order.begin(), order.end(), std::mt19937_64(9));
    Tensor tn(ctx, "nbr", c.rows, c.volume, DType::I32), torder(ctx, "order", c.rows, 1, DType::I32);
    tn.uploadInts(nbr);
    torder.uploadInts(order);
    Tensor tx = Tensor::fromHost(ctx, "x", c.in_rows, c.cin, x);
    Tensor tw = Tensor::fromHost(ctx, "W", uint64_t(c.volume) * c.cin, c.cout, w);
    Tensor tb = Tensor::fromHost(ctx, "b", 1, c.cout, b), out = Tensor::fromHost(ctx, "out", c.rows, c.cout, old);
    GemmEpilogue ep;
    ep.bias = &tb;
    ep.relu = e.relu;
    ep.accumulate = e.accumulate;
    rt::Stream s(ctx);
    implicitGemmConv(s, tn, e.mirror, tx, tw, out, ep, o, e.ordered ? &torder : nullptr);
    s.submitAndWait();

    std::vector<int32_t> used = nbr;  // the map as the kernel reads it: columns reversed when mirrored
    for (uint64_t r = 0; r < c.rows && e.mirror; ++r)
      std::reverse(used.begin() + r * c.volume, used.begin() + (r + 1) * c.volume);
    const std::vector<float> per_row = convForwardReference(used, c.volume, x, c.cin, w, c.cout, b);
    std::vector<float> want = old;
    for (uint64_t p = 0; p < c.rows; ++p) {
      for (uint32_t j = 0; j < c.cout; ++j) {
        float& v = want[uint64_t(order[p]) * c.cout + j];
        v = per_row[p * c.cout + j] + (e.accumulate ? v : 0.0f);
        if (e.relu) v = std::max(v, 0.0f);
      }
    }
    lightloc::test::expectClose(out.download(), want, 1e-4, 1e-4, "sparse conv output");
  }
};

TEST_F(SparseConvTiledTest, AwkwardShapesEveryTile) {
  const MapCase cases[] = {{1, 1, 1, 1, 1},      {13, 7, 3, 5, 27},   {100, 50, 7, 36, 27},
                           {37, 20, 33, 70, 27}, {64, 64, 64, 64, 8}, {0, 5, 3, 4, 27}};
  for (const MapCase& c : cases) {
    for (const rt::SparseConvTile& t : kTiles) check(c, tiled(t));
  }
}

TEST_F(SparseConvTiledTest, EpilogueMirrorAndOrderedRows) {
  const MapCase c{45, 30, 10, 20, 27};
  for (const rt::SparseConvTile& t : {kTiles[0], kTiles[1]}) {
    check(c, tiled(t), {.mirror = true});
    check(c, tiled(t), {.ordered = true, .relu = true});
    check(c, tiled(t), {.mirror = true, .ordered = true, .accumulate = true});
    check(c, tiled(t), {.relu = true, .accumulate = true});
  }
}

TEST_F(SparseConvTiledTest, ChunkedBindings) {
  SparseConvOptions o = tiled(kTiles[1]);
  o.max_binding_bytes = 2048;  // 64-row windows of the input, 16-row chunks of the output
  check({200, 200, 7, 9, 3}, o, {.relu = true});
  check({200, 200, 7, 9, 3}, o, {.accumulate = true});
}

TEST_F(SparseConvTiledTest, MoreThan65535WorkgroupsAlongOneAxis) {
  const rt::SparseConvTile one{8, 1, 8, 1};  // one thread per 8-row workgroup: a tall grid, quick
  check({65535 * 8 + 13, 3, 1, 1, 1}, tiled(one));
}

TEST_F(SparseConvTiledTest, LayersForwardAndBackwardMatchDenseConvolution) {
  struct Case {
    int32_t tensor_stride, kernel_size, stride;
    uint32_t cin, cout;
  };
  for (const Case& c : {Case{1, 3, 1, 3, 5}, Case{1, 3, 2, 7, 12}, Case{2, 3, 1, 9, 6}}) {
    SCOPED_TRACE(std::to_string(c.cin) + "->" + std::to_string(c.cout) + " s" + std::to_string(c.stride));
    CoordinateManager m(context());
    rt::Stream s(context());
    const auto coords = test::randomCoordinates(2, 4, c.tensor_stride, 0.3, 40 + c.cin);
    const SparseConvSpec spec{c.cin, c.cout, c.kernel_size, c.stride};
    SparseTensor in{m.fromCoordinates(s, coords, c.tensor_stride), {}};
    const auto x = randomFloats(in.rows() * c.cin, 1), w = randomFloats(uint64_t(spec.volume()) * c.cin * c.cout, 2);
    const auto b = randomFloats(c.cout, 3);
    in.features = Tensor::fromHost(context(), "x", in.rows(), c.cin, x);
    Tensor weights = Tensor::fromHost(context(), "W", uint64_t(spec.volume()) * c.cin, c.cout, w);
    Tensor bias = Tensor::fromHost(context(), "b", 1, c.cout, b);
    const SparseConvOptions o = tiled(kTiles[1]);
    SparseTensor out = sparseConvForward(s, m, in, spec, weights, &bias, false, o);
    const auto dy = randomFloats(out.rows() * c.cout, 4);
    Tensor grad_out = Tensor::fromHost(context(), "dY", out.rows(), c.cout, dy);
    SparseConvGradients g = sparseConvBackward(s, m, in, spec, weights, grad_out, o);
    s.submitAndWait();
    const auto& out_coords = out.map->hostCoordinates();
    const auto want = test::denseConvReference(coords, x, c.tensor_stride, c.cin, out_coords, w, c.cout, b, 3);
    lightloc::test::expectClose(out.features.download(), want, 1e-4, 1e-4, "forward");
    std::vector<float> gx, gw;
    test::denseConvBackwardReference(coords, x, c.tensor_stride, c.cin, out_coords, w, c.cout, dy, 3, gx, gw);
    lightloc::test::expectClose(g.input.download(), gx, 1e-4, 1e-4, "input gradient");
    lightloc::test::expectClose(g.weights.download(), gw, 1e-4, 1e-4, "weight gradient");
  }
}

TEST_F(SparseConvTiledTest, RerunsAreBitIdentical) {
  const MapCase c{300, 200, 16, 20, 27};
  auto& ctx = context();
  Tensor tn(ctx, "nbr", c.rows, c.volume, DType::I32);
  tn.uploadInts(randomMap(c, 1));
  Tensor tx = Tensor::fromHost(ctx, "x", c.in_rows, c.cin, randomFloats(c.in_rows * c.cin, 2));
  Tensor tw =
      Tensor::fromHost(ctx, "W", uint64_t(c.volume) * c.cin, c.cout, randomFloats(c.volume * c.cin * c.cout, 3));
  std::vector<float> runs[2];
  for (auto& r : runs) {
    Tensor out(ctx, "out", c.rows, c.cout);
    rt::Stream s(ctx);
    implicitGemmConv(s, tn, false, tx, tw, out, {}, tiled(kTiles[1]));
    s.submitAndWait();
    r = out.download();
  }
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * 4));
}

TEST_F(SparseConvTiledTest, TilesBeyondTheDeviceAreRefusedByName) {
  auto& ctx = context();
  Tensor tn(ctx, "nbr", 4, 27, DType::I32), tx(ctx, "x", 4, 8), tw(ctx, "W", 27 * 8, 256);
  Tensor out(ctx, "encoder features", 4, 256);
  rt::Stream s(ctx);
  try {
    implicitGemmConv(s, tn, false, tx, tw, out, {}, tiled({64, 64, 1, 1}));  // 4,096 threads
    FAIL() << "expected a device error";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("encoder features"), std::string::npos) << e.what();
  }
  EXPECT_THROW(implicitGemmConv(s, tn, false, tx, tw, out, {}, tiled({12, 16, 5, 4})), Error) << "5 does not divide 12";
}

}  // namespace
}  // namespace lightloc::ops::sparse
