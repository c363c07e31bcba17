// Sparse convolution forward and backward against an independent dense 3-D convolution, a naive
// CPU sparse reference on larger inputs and finite differences; weight layout, chunking,
// determinism.
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_reference.h"

#include "base/error.h"
#include "tests/ops/sparse/sparse_test_util.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using lightloc::test::randomFloats;

struct ConvCase {
  int32_t tensor_stride, kernel_size, stride;
  uint32_t cin, cout;
};

std::string describeCase(const ConvCase& c) {
  return "tensor stride " + std::to_string(c.tensor_stride) + " k" + std::to_string(c.kernel_size) + " s" +
         std::to_string(c.stride) + " " + std::to_string(c.cin) + "->" + std::to_string(c.cout);
}

class SparseConvTest : public GpuTest {
 protected:
  struct Layer {
    SparseTensor in;
    SparseConvSpec spec;
    std::vector<float> x, w, b;
    Tensor weights, bias;
  };

  Layer makeLayer(CoordinateManager& m, const std::vector<int32_t>& coords, const ConvCase& c, uint64_t seed) {
    rt::Stream s(context());
    Layer l;
    l.spec = {c.cin, c.cout, c.kernel_size, c.stride};
    l.in.map = m.fromCoordinates(s, coords, c.tensor_stride);
    l.x = randomFloats(l.in.rows() * c.cin, seed);
    l.w = randomFloats(uint64_t(l.spec.volume()) * c.cin * c.cout, seed + 1, -0.5f, 0.5f);
    l.b = randomFloats(c.cout, seed + 2);
    l.in.features = Tensor::fromHost(context(), "x", l.in.rows(), c.cin, l.x);
    l.weights = Tensor::fromHost(context(), "W", uint64_t(l.spec.volume()) * c.cin, c.cout, l.w);
    l.bias = Tensor::fromHost(context(), "b", 1, c.cout, l.b);
    return l;
  }
};

TEST_F(SparseConvTest, ForwardAndGradientsMatchDenseConvolution) {
  const ConvCase cases[] = {{1, 3, 1, 3, 5}, {1, 3, 2, 7, 12}, {2, 3, 2, 4, 8},
                            {2, 3, 1, 9, 6}, {1, 1, 1, 6, 10}, {4, 1, 2, 5, 3}};
  // Auto picks per product (rows for narrow forwards on lavapipe); Rows and Pairs force one way.
  for (const ConvCase& c : cases) {
    for (SparseConvAlgorithm algorithm :
         {SparseConvAlgorithm::Auto, SparseConvAlgorithm::Rows, SparseConvAlgorithm::Pairs}) {
      SCOPED_TRACE(describeCase(c) + ", algorithm " + std::to_string(int(algorithm)));
      SparseConvOptions o;
      o.algorithm = algorithm;
      CoordinateManager m(context());
      const auto coords = test::randomCoordinates(3, 4, c.tensor_stride, 0.3, 100 + c.cin);
      Layer l = makeLayer(m, coords, c, 7 * c.cout);
      rt::Stream s(context());
      SparseTensor out = sparseConvForward(s, m, l.in, l.spec, l.weights, &l.bias, false, o);
      const auto dy = randomFloats(out.rows() * c.cout, 55);
      Tensor grad_out = Tensor::fromHost(context(), "dY", out.rows(), c.cout, dy);
      SparseConvGradients g = sparseConvBackward(s, m, l.in, l.spec, l.weights, grad_out, o);
      s.submitAndWait();

      const auto& out_coords = out.map->hostCoordinates();
      const auto expect_set =
          c.stride == 2 ? test::sortedRows(stridedReference(coords, 2 * c.tensor_stride)) : test::sortedRows(coords);
      EXPECT_EQ(test::sortedRows(out_coords), expect_set) << "output coordinate set";
      EXPECT_EQ(out.tensorStride(), c.tensor_stride * c.stride);
      const auto want =
          test::denseConvReference(coords, l.x, c.tensor_stride, c.cin, out_coords, l.w, c.cout, l.b, c.kernel_size);
      lightloc::test::expectClose(out.features.download(), want, 1e-4, 1e-4, "forward");
      std::vector<float> gx, gw;
      test::denseConvBackwardReference(coords, l.x, c.tensor_stride, c.cin, out_coords, l.w, c.cout, dy, c.kernel_size,
                                       gx, gw);
      lightloc::test::expectClose(g.input.download(), gx, 1e-4, 1e-4, "input gradient");
      lightloc::test::expectClose(g.weights.download(), gw, 1e-4, 1e-4, "weight gradient");
      std::vector<float> gb(c.cout, 0.0f);
      for (size_t o = 0; o < out.rows(); ++o) {
        for (size_t j = 0; j < c.cout; ++j) gb[j] += dy[o * c.cout + j];
      }
      lightloc::test::expectClose(g.bias.download(), gb, 1e-4, 1e-4, "bias gradient");
    }
  }
}

TEST_F(SparseConvTest, GradientsMatchFiniteDifferences) {
  for (SparseConvAlgorithm algorithm : {SparseConvAlgorithm::Rows, SparseConvAlgorithm::Pairs}) {
    SCOPED_TRACE("algorithm " + std::to_string(int(algorithm)));
    SparseConvOptions o;
    o.algorithm = algorithm;
    CoordinateManager m(context());
    const ConvCase c{1, 3, 2, 3, 4};
    const auto coords = test::randomCoordinates(2, 3, 1, 0.4, 77);
    Layer l = makeLayer(m, coords, c, 78);
    rt::Stream s(context());
    SparseTensor out = sparseConvForward(s, m, l.in, l.spec, l.weights, &l.bias, false, o);
    const auto loss_w = randomFloats(out.rows() * c.cout, 79);
    Tensor grad_out = Tensor::fromHost(context(), "dY", out.rows(), c.cout, loss_w);
    SparseConvGradients g = sparseConvBackward(s, m, l.in, l.spec, l.weights, grad_out, o);
    s.submitAndWait();
    auto loss = [&](const std::vector<float>& x, const std::vector<float>& w) {
      l.in.features.upload(x);
      l.weights.upload(w);
      rt::Stream fs(context());
      SparseTensor y = sparseConvForward(fs, m, l.in, l.spec, l.weights, &l.bias, false, o);
      fs.submitAndWait();
      return lightloc::test::weightedSum(y.features.download(), loss_w);
    };
    const std::vector<size_t> only = {0, 1, 5, 17, 40, 63};
    const auto nx =
        lightloc::test::numericGradient([&](const std::vector<float>& x) { return loss(x, l.w); }, l.x, 1e-2, only);
    EXPECT_TRUE(lightloc::test::gradientsMatch(g.input.download(), nx, 1e-2, 1e-3, nullptr, only));
    const std::vector<size_t> only_w = {0, 3, 13 * 12 + 5, 26 * 12 + 11, 100};
    const auto nw =
        lightloc::test::numericGradient([&](const std::vector<float>& w) { return loss(l.x, w); }, l.w, 1e-2, only_w);
    EXPECT_TRUE(lightloc::test::gradientsMatch(g.weights.download(), nw, 1e-2, 1e-3, nullptr, only_w));
  }
}

TEST_F(SparseConvTest, LargerInputsMatchNaiveSparseReference) {
  const ConvCase cases[] = {{1, 3, 1, 32, 32}, {2, 3, 2, 64, 36}};
  for (const ConvCase& c : cases) {
    SCOPED_TRACE(describeCase(c));
    CoordinateManager m(context());
    const auto coords = test::randomCoordinates(2, 12, c.tensor_stride, 0.12, 5);
    Layer l = makeLayer(m, coords, c, 9);
    rt::Stream s(context());
    SparseTensor out = sparseConvForward(s, m, l.in, l.spec, l.weights, &l.bias, true);
    const auto dy = randomFloats(out.rows() * c.cout, 10);
    Tensor grad_out = Tensor::fromHost(context(), "dY", out.rows(), c.cout, dy);
    SparseConvGradients g = sparseConvBackward(s, m, l.in, l.spec, l.weights, grad_out);
    s.submitAndWait();
    const auto nbr = neighbourTableReference(out.map->hostCoordinates(), coords, 3, c.tensor_stride);
    auto want = convForwardReference(nbr, 27, l.x, c.cin, l.w, c.cout, l.b);
    for (float& v : want) v = std::max(v, 0.0f);
    lightloc::test::expectClose(out.features.download(), want, 1e-4, 1e-4, "forward + ReLU");
    std::vector<float> gx, gw;
    convBackwardReference(nbr, 27, l.x, l.in.rows(), c.cin, l.w, c.cout, dy, gx, gw);
    lightloc::test::expectClose(g.input.download(), gx, 1e-4, 1e-4, "input gradient");
    lightloc::test::expectClose(g.weights.download(), gw, 1e-4, 1e-3, "weight gradient");
  }
}

TEST_F(SparseConvTest, HandBuiltWeightLayout) {
  CoordinateManager m(context());
  rt::Stream s(context());
  // Row 0 at the origin, row 1 at +x: offset 14 (+1, 0, 0) from row 0, offset 12 from row 1.
  SparseTensor in;
  in.map = m.fromCoordinates(s, std::vector<int32_t>{0, 0, 0, 0, 0, 1, 0, 0}, 1);
  in.features = Tensor::fromHost(context(), "x", 2, 2, std::vector<float>{1, 2, 3, 4});
  // W[k][c][j] = 100 k + 10 c + j: row k * Cin + c, column j.
  std::vector<float> w(27 * 2 * 3);
  for (int k = 0; k < 27; ++k) {
    for (int c = 0; c < 2; ++c) {
      for (int j = 0; j < 3; ++j) w[(k * 2 + c) * 3 + j] = float(100 * k + 10 * c + j);
    }
  }
  Tensor weights = Tensor::fromHost(context(), "W", 54, 3, w);
  SparseTensor out = sparseConvForward(s, m, in, {2, 3, 3, 1}, weights, nullptr, false);
  s.submitAndWait();
  auto dot = [&](int k, float x0, float x1, int j) { return x0 * w[(k * 2) * 3 + j] + x1 * w[(k * 2 + 1) * 3 + j]; };
  std::vector<float> want(6);
  for (int j = 0; j < 3; ++j) {
    want[j] = dot(13, 1, 2, j) + dot(14, 3, 4, j);
    want[3 + j] = dot(13, 3, 4, j) + dot(12, 1, 2, j);
  }
  EXPECT_EQ(out.features.download(), want);
}

TEST_F(SparseConvTest, ChunkedBindingsAndSplitsMatchUnchunked) {
  CoordinateManager m(context());
  const ConvCase c{1, 3, 2, 5, 6};
  const auto coords = test::randomCoordinates(2, 6, 1, 0.3, 13);
  Layer l = makeLayer(m, coords, c, 14);
  auto run = [&](const SparseConvOptions& o, std::vector<float>& y, std::vector<float>& gx, std::vector<float>& gw) {
    rt::Stream s(context());
    SparseTensor out = sparseConvForward(s, m, l.in, l.spec, l.weights, &l.bias, true, o);
    Tensor grad_out = Tensor::fromHost(context(), "dY", out.rows(), c.cout, randomFloats(out.rows() * c.cout, 15));
    SparseConvGradients g = sparseConvBackward(s, m, l.in, l.spec, l.weights, grad_out, o);
    s.submitAndWait();
    y = out.features.download();
    gx = g.input.download();
    gw = g.weights.download();
  };
  std::vector<float> y0, gx0, gw0, y1, gx1, gw1;
  run({}, y0, gx0, gw0);  // mask-ordered rows, whole bindings
  SparseConvOptions natural;
  natural.natural_order = true;
  run(natural, y1, gx1, gw1);
  EXPECT_EQ(y1, y0) << "the row order of the tiles does not change a forward sum";
  // The default input gradient runs over the pair list on lavapipe (offset by offset into the
  // output), the natural order over map rows: the same sum, rounded in another order.
  lightloc::test::expectClose(gx1, gx0, 1e-5, 1e-5, "natural-order input gradient");
  lightloc::test::expectClose(gw1, gw0, 1e-5, 1e-5, "natural-order weight gradient");
  for (bool natural_order : {true, false}) {
    SCOPED_TRACE(natural_order ? "natural order" : "mask order");
    SparseConvOptions chunked;
    chunked.natural_order = natural_order;
    chunked.max_binding_bytes = 8192;  // 256-row windows of 32-byte rows: several per operand
    ASSERT_GT(l.in.rows() * 32, 3 * 8192u) << "the case must need several input windows";
    run(chunked, y1, gx1, gw1);
    lightloc::test::expectClose(y1, y0, 1e-5, 1e-5, "forward");
    lightloc::test::expectClose(gx1, gx0, 1e-5, 1e-5, "input gradient");
    lightloc::test::expectClose(gw1, gw0, 1e-5, 1e-5, "weight gradient");
  }
  SparseConvOptions split;  // the slabs of a split weight gradient, reduced in a fixed order
  split.wgrad_splits = 3;
  split.wgrad_channels = 4;  // another channel tiling: 2 tiles for 5 input channels
  split.tile_rows = 12;      // and another row tiling of the forward (12 rows over a subgroup)
  run(split, y1, gx1, gw1);
  EXPECT_EQ(y1, y0);
  lightloc::test::expectClose(gw1, gw0, 1e-5, 1e-5, "split weight gradient");
}

TEST_F(SparseConvTest, RerunsAreBitIdentical) {
  CoordinateManager m(context());
  const ConvCase c{1, 3, 1, 16, 20};
  Layer l = makeLayer(m, test::randomCoordinates(2, 8, 1, 0.25, 21), c, 22);
  Tensor grad_out = Tensor::fromHost(context(), "dY", l.in.rows(), c.cout, randomFloats(l.in.rows() * c.cout, 23));
  std::vector<float> first[3];
  for (int rep = 0; rep < 2; ++rep) {
    rt::Stream s(context());
    SparseTensor out = sparseConvForward(s, m, l.in, l.spec, l.weights, &l.bias, false);
    SparseConvGradients g = sparseConvBackward(s, m, l.in, l.spec, l.weights, grad_out);
    s.submitAndWait();
    std::vector<float> now[3] = {out.features.download(), g.input.download(), g.weights.download()};
    for (int t = 0; t < 3 && rep == 1; ++t) {
      ASSERT_EQ(now[t].size(), first[t].size());
      EXPECT_EQ(std::memcmp(now[t].data(), first[t].data(), now[t].size() * 4), 0) << "output " << t;
    }
    for (int t = 0; t < 3; ++t) first[t] = std::move(now[t]);
  }
}

TEST_F(SparseConvTest, RejectsMismatchedShapes) {
  CoordinateManager m(context());
  Layer l = makeLayer(m, test::randomCoordinates(1, 3, 1, 0.5, 3), {1, 3, 1, 4, 4}, 4);
  rt::Stream s(context());
  Tensor wrong(context(), "W wrong", 27 * 4, 5);
  EXPECT_THROW(sparseConvForward(s, m, l.in, l.spec, wrong, nullptr, false), Error);
  SparseConvSpec spec = l.spec;
  spec.in_channels = 5;
  EXPECT_THROW(sparseConvForward(s, m, l.in, spec, l.weights, nullptr, false), Error);
  Tensor bad_grad(context(), "dY wrong", l.in.rows() + 1, 4);
  EXPECT_THROW(sparseConvBackward(s, m, l.in, l.spec, l.weights, bad_grad), Error);
}

}  // namespace
}  // namespace lightloc::ops::sparse
