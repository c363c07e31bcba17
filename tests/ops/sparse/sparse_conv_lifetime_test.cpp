// A chain of sparse convolutions whose inputs, weights and outputs are all dropped right after
// recording still computes the dense reference: the stream owns what it binds (runtime/stream.h).
#include "ops/elementwise.h"
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_conv.h"

#include "tests/ops/sparse/sparse_test_util.h"
#include "tests/support/gpu_test.h"

#include <memory>
#include <vector>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using lightloc::test::randomFloats;

class SparseConvLifetimeTest : public GpuTest {};

// conv A (3^3, stride 1, 5 -> 6 channels) then conv B (3^3, stride 2, 6 -> 4) on its output. B
// builds a new kernel map, which submits the stream in the middle (running A and ending the
// stream's hold of A's bindings); B is recorded after that and reads A's output, which the block
// drops before the final submit along with B's weights and output. Before the stream owned
// lifetimes this took the keepAlive calls in sparseConvForward; without them the dropped buffers
// are destroyed under the recorded command buffer and their memory goes to the clobber tensors,
// which overwrite it. Checked by disabling Stream::retain(): the layer reports the invalidated
// command buffer (any message fails the test) and lavapipe crashes in the submit.
TEST_F(SparseConvLifetimeTest, DroppedInputsWeightsAndOutputsStillComputeTheChain) {
  rt::Context& ctx = context();
  const uint32_t c0 = 5, c1 = 6, c2 = 4;
  const SparseConvSpec spec_a{c0, c1, 3, 1}, spec_b{c1, c2, 3, 2};
  const auto coords = test::randomCoordinates(2, 4, 1, 0.3, 42);
  const auto x = randomFloats(coords.size() / 4 * c0, 1);
  const auto wa = randomFloats(uint64_t(spec_a.volume()) * c0 * c1, 2, -0.5f, 0.5f), ba = randomFloats(c1, 3);
  const auto wb = randomFloats(uint64_t(spec_b.volume()) * c1 * c2, 4, -0.5f, 0.5f), bb = randomFloats(c2, 5);

  CoordinateManager manager(ctx);
  rt::Stream s(ctx);
  Tensor result;
  std::shared_ptr<const CoordinateMap> mid_map, out_map;
  {
    SparseTensor in{manager.fromCoordinates(s, coords, 1), {}};
    in.features = Tensor::fromHost(ctx, "x", in.rows(), c0, x);
    const Tensor w_a = Tensor::fromHost(ctx, "W_a", uint64_t(spec_a.volume()) * c0, c1, wa);
    const Tensor b_a = Tensor::fromHost(ctx, "b_a", 1, c1, ba);
    const Tensor w_b = Tensor::fromHost(ctx, "W_b", uint64_t(spec_b.volume()) * c1, c2, wb);
    const Tensor b_b = Tensor::fromHost(ctx, "b_b", 1, c2, bb);
    const SparseTensor a = sparseConvForward(s, manager, in, spec_a, w_a, &b_a, false);
    const SparseTensor b = sparseConvForward(s, manager, a, spec_b, w_b, &b_b, false);
    mid_map = a.map;
    out_map = b.map;
    result = Tensor(ctx, "result", b.rows(), c2);
    copy(s, b.features, result);
  }
  std::vector<Tensor> clobber;
  for (int i = 0; i < 8; ++i) {
    clobber.push_back(Tensor::fromHost(ctx, "clobber", 64, 8, std::vector<float>(64 * 8, 1e30f)));
  }
  s.submitAndWait();
  EXPECT_EQ(s.retainedBuffers(), 0u);

  const auto& mid_coords = mid_map->hostCoordinates();
  const auto mid = test::denseConvReference(coords, x, 1, c0, mid_coords, wa, c1, ba, 3);
  const auto want = test::denseConvReference(mid_coords, mid, 1, c1, out_map->hostCoordinates(), wb, c2, bb, 3);
  lightloc::test::expectClose(result.download(), want, 1e-4, 1e-4, "conv chain of dropped tensors");
}

}  // namespace
}  // namespace lightloc::ops::sparse
