// The LightLoc encoder: released state-dict names, shapes and parameter count at full width (from
// the shapes, nothing allocated), and at small widths the forward against a CPU composition of
// the sparse reference convolutions, determinism, input checks and a save/load round trip.
#include "lightloc/model/encoder.h"

#include "base/error.h"
#include "ops/sparse/sparse_reference.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

namespace lightloc::model {
using ops::sparse::CoordinateManager;
namespace {

using ops::sparse::SparseTensor;
using test::GpuTest;

class EncoderTest : public GpuTest {
 protected:
  // Small widths with distinct values so that a swapped layer changes a shape.
  static EncoderConfig smallConfig(uint64_t seed) {
    EncoderConfig config;
    config.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
    config.seed = seed;
    return config;
  }

  // Distinct random voxels of two batch elements in [-extent, extent)^3, shuffled, so that the
  // strided maps' first-occurrence order is not the sorted order.
  static std::vector<int32_t> randomVoxels(int32_t extent, double occupancy, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::bernoulli_distribution occupied(occupancy);
    std::vector<std::array<int32_t, 4>> rows;
    for (int32_t b = 0; b < 2; ++b)
      for (int32_t x = -extent; x < extent; ++x)
        for (int32_t y = -extent; y < extent; ++y)
          for (int32_t z = -extent; z < extent; ++z)
            if (occupied(rng)) rows.push_back({b, x, y, z});
    std::shuffle(rows.begin(), rows.end(), rng);
    std::vector<int32_t> out;
    for (const auto& r : rows) out.insert(out.end(), r.begin(), r.end());
    return out;
  }

  SparseTensor makeInput(CoordinateManager& manager, const std::vector<int32_t>& coords,
                         const std::vector<float>& features) {
    rt::Stream s(context());
    SparseTensor in;
    in.map = manager.fromCoordinates(s, coords, 1);
    in.features = ops::Tensor::fromHost(context(), "points", in.rows(), 3, features);
    return in;
  }

  // Runs the encoder on fresh maps and returns the output (submitted).
  SparseTensor run(Encoder& encoder, const std::vector<int32_t>& coords, const std::vector<float>& features) {
    CoordinateManager manager(context());
    SparseTensor in = makeInput(manager, coords, features);
    rt::Stream s(context());
    SparseTensor out = encoder.forward(s, manager, in);
    s.submitAndWait();
    return out;
  }
};

// A host sparse tensor: coordinates (rows x 4), tensor stride and features (rows x channels).
struct HostSparse {
  std::vector<int32_t> coords;
  int32_t stride = 1;
  std::vector<float> features;
  uint64_t channels = 0;
};

// One layer of the encoder on the host, from the sparse references and the encoder's weights.
HostSparse referenceLayer(Encoder& encoder, size_t index, const HostSparse& in) {
  const EncoderLayer& layer = encoder.layers().at(index);
  HostSparse out;
  out.stride = in.stride * layer.conv.stride;
  out.coords = layer.conv.stride == 2 ? ops::sparse::stridedReference(in.coords, out.stride) : in.coords;
  out.channels = layer.conv.out_channels;
  const auto nbr = ops::sparse::neighbourTableReference(out.coords, in.coords, layer.conv.kernel_size, in.stride);
  out.features = ops::sparse::convForwardReference(nbr, layer.conv.volume(), in.features, in.channels,
                                                   encoder.kernelOf(index).value.download(), out.channels,
                                                   encoder.biasOf(index).value.download());
  if (layer.relu) {
    for (float& v : out.features) v = std::max(v, 0.0f);
  }
  return out;
}

HostSparse referenceAdd(HostSparse a, const HostSparse& b) {
  for (size_t i = 0; i < a.features.size(); ++i) a.features[i] += b.features[i];
  return a;
}

// The released forward composed from the host references, layer by layer.
HostSparse referenceEncoder(Encoder& encoder, const HostSparse& in) {
  HostSparse x = referenceLayer(encoder, 0, in);
  x = referenceLayer(encoder, 1, x);
  x = referenceLayer(encoder, 2, x);
  HostSparse res = referenceLayer(encoder, 3, x);
  x = referenceLayer(encoder, 4, res);
  x = referenceLayer(encoder, 5, x);
  x = referenceLayer(encoder, 6, x);
  res = referenceAdd(res, x);
  x = referenceLayer(encoder, 7, res);
  x = referenceLayer(encoder, 8, x);
  x = referenceLayer(encoder, 9, x);
  return referenceAdd(referenceLayer(encoder, 10, res), x);
}

TEST_F(EncoderTest, FullWidthMatchesReleasedStateDict) {
  const EncoderConfig config;
  EXPECT_EQ(encoderParameterCount(config), 15781632u);
  const std::vector<EncoderLayer> layers = encoderLayers(config);
  std::vector<std::string> described;
  for (const EncoderLayer& l : layers) {
    const uint64_t k = l.conv.volume();
    described.push_back(l.name + (k == 27 ? "[27," : "[") + std::to_string(l.conv.in_channels) + "," +
                        std::to_string(l.conv.out_channels) + "] s" + std::to_string(l.conv.stride) +
                        (l.relu ? " relu" : ""));
  }
  const std::vector<std::string> want = {
      "conv1[27,3,32] s1 relu",         "conv2[27,32,64] s2 relu",        "conv3[27,64,128] s2 relu",
      "conv4[27,128,256] s2 relu",      "res1_conv1[27,256,256] s1 relu", "res1_conv2[256,256] s1 relu",
      "res1_conv3[27,256,256] s1 relu", "res2_conv1[27,256,512] s1 relu", "res2_conv2[512,512] s1 relu",
      "res2_conv3[27,512,512] s1 relu", "res2_skip[256,512] s1"};
  EXPECT_EQ(described, want);
}

TEST_F(EncoderTest, ParametersAreNamedAndShapedAsTheStateDict) {
  Encoder encoder(context(), smallConfig(3));
  std::vector<std::string> described;
  for (ops::Parameter* p : ops::parameters(encoder)) {
    described.push_back(p->name + "[" + std::to_string(p->value.rows()) + "," + std::to_string(p->value.cols()) + "]" +
                        (p->vector ? " vector" : ""));
  }
  const std::vector<std::string> want = {
      "conv1.net.0.kernel[81,4]",       "conv1.net.0.bias[1,4]",        "conv2.net.0.kernel[108,5]",
      "conv2.net.0.bias[1,5]",          "conv3.net.0.kernel[135,6]",    "conv3.net.0.bias[1,6]",
      "conv4.net.0.kernel[162,7]",      "conv4.net.0.bias[1,7]",        "res1_conv1.net.0.kernel[189,5]",
      "res1_conv1.net.0.bias[1,5]",     "res1_conv2.net.0.kernel[5,6]", "res1_conv2.net.0.bias[1,6]",
      "res1_conv3.net.0.kernel[162,7]", "res1_conv3.net.0.bias[1,7]",   "res2_conv1.net.0.kernel[189,8]",
      "res2_conv1.net.0.bias[1,8]",     "res2_conv2.net.0.kernel[8,9]", "res2_conv2.net.0.bias[1,9]",
      "res2_conv3.net.0.kernel[243,9]", "res2_conv3.net.0.bias[1,9]",   "res2_skip.net.0.kernel[7,9]",
      "res2_skip.net.0.bias[1,9]"};
  EXPECT_EQ(described, want);
  EXPECT_EQ(encoder.parameterCount(), encoderParameterCount(smallConfig(3)));
  EXPECT_EQ(encoder.parameterCount(), ops::parameterCount(encoder));
  // MinkowskiEngine's init bound 1/sqrt(Cin K): conv1's is 1/9.
  for (float v : encoder.kernelOf(0).value.download()) ASSERT_LE(std::abs(v), 1.0f / 9.0f);
}

TEST_F(EncoderTest, RejectsBadConfigAndInput) {
  EncoderConfig bad = smallConfig(0);
  bad.conv_planes[6] = 3;
  EXPECT_THROW(encoderLayers(bad), InputError);
  bad = smallConfig(0);
  bad.conv_planes[2] = 0;
  EXPECT_THROW(Encoder(context(), bad), InputError);

  Encoder encoder(context(), smallConfig(0));
  CoordinateManager manager(context());
  const auto coords = randomVoxels(2, 0.5, 4);
  SparseTensor in = makeInput(manager, coords, test::randomFloats(coords.size() / 4 * 3, 5));
  rt::Stream s(context());
  SparseTensor wrong = in;
  wrong.features = ops::Tensor(context(), "four", in.rows(), 4);
  EXPECT_THROW(encoder.forward(s, manager, wrong), InputError);
  wrong = in;
  wrong.map = manager.strided(s, in.map, 2);
  EXPECT_THROW(encoder.forward(s, manager, wrong), InputError);
  EXPECT_THROW(encoder.forward(s, in.features, {}), Error);
}

TEST_F(EncoderTest, ForwardMatchesComposedSparseReferences) {
  Encoder encoder(context(), smallConfig(11));
  const auto coords = randomVoxels(6, 0.3, 21);
  const uint64_t rows = coords.size() / 4;
  const auto features = test::randomFloats(rows * 3, 22, -5.0f, 5.0f);
  const SparseTensor out = run(encoder, coords, features);

  const HostSparse want = referenceEncoder(encoder, HostSparse{coords, 1, features, 3});
  EXPECT_EQ(out.tensorStride(), 8);
  EXPECT_EQ(out.channels(), 9u);
  ASSERT_GT(out.rows(), 10u);
  EXPECT_EQ(out.map->batches(), 2u);
  EXPECT_EQ(out.map->hostCoordinates(), want.coords);
  const auto got = out.features.download();
  test::expectClose(got, want.features, 1e-4, 1e-4, "encoder output");
  // No ReLU after the final addition: the skip's sign must come through somewhere.
  EXPECT_TRUE(std::any_of(got.begin(), got.end(), [](float v) { return v < 0.0f; }));
}

TEST_F(EncoderTest, ForwardIsDeterministicAndSeeded) {
  const auto coords = randomVoxels(5, 0.3, 31);
  const auto features = test::randomFloats(coords.size() / 4 * 3, 32, -5.0f, 5.0f);
  Encoder a(context(), smallConfig(7));
  Encoder b(context(), smallConfig(7));
  const auto first = run(a, coords, features).features.download();
  const auto second = run(a, coords, features).features.download();
  const auto other = run(b, coords, features).features.download();
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(std::memcmp(first.data(), second.data(), first.size() * sizeof(float)), 0);
  ASSERT_EQ(first.size(), other.size());
  EXPECT_EQ(std::memcmp(first.data(), other.data(), first.size() * sizeof(float)), 0) << "same seed, same weights";
  Encoder c(context(), smallConfig(8));
  EXPECT_NE(c.kernelOf(0).value.download(), a.kernelOf(0).value.download());
}

// He initialisation: zero biases, kernels N(0, 2 / fan_in); Minkowski's: uniform +-1/sqrt(fan_in).
TEST_F(EncoderTest, InitialisationsFollowTheirDistributions) {
  EncoderConfig he = smallConfig(3), mink = smallConfig(3);
  he.conv_planes = {32, 32, 32, 32, 32, 32, 32, 32, 32};
  mink.conv_planes = he.conv_planes;
  he.init = EncoderInit::kHeNormal;
  Encoder a(context(), he), b(context(), mink);
  for (size_t i = 0; i < a.layers().size(); ++i) {
    SCOPED_TRACE(a.layers()[i].name);
    const double fan_in = double(a.kernelOf(i).value.rows());
    const auto k = a.kernelOf(i).value.download();
    double sq = 0.0;
    for (float v : k) sq += double(v) * v;
    EXPECT_NEAR(std::sqrt(sq / k.size()), std::sqrt(2.0 / fan_in), 0.1 * std::sqrt(2.0 / fan_in));
    for (float v : a.biasOf(i).value.download()) EXPECT_EQ(v, 0.0f);
    const auto km = b.kernelOf(i).value.download();
    const float bound = 1.0f / std::sqrt(float(fan_in));
    EXPECT_LE(*std::max_element(km.begin(), km.end()), bound);
    EXPECT_GE(*std::min_element(km.begin(), km.end()), -bound);
    const auto bm = b.biasOf(i).value.download();
    EXPECT_GT(*std::max_element(bm.begin(), bm.end()), 0.0f) << "Minkowski biases are drawn, not zero";
  }
}

// scaleOutput multiplies the output features by the factor (both init kinds, biases included).
TEST_F(EncoderTest, ScaleOutputScalesTheFeaturesExactly) {
  const auto coords = randomVoxels(5, 0.3, 51);
  const auto features = test::randomFloats(coords.size() / 4 * 3, 52, -5.0f, 5.0f);
  for (EncoderInit init : {EncoderInit::kMinkowski, EncoderInit::kHeNormal}) {
    EncoderConfig config = smallConfig(4);
    config.init = init;
    Encoder encoder(context(), config);
    const auto before = run(encoder, coords, features).features.download();
    encoder.scaleOutput(4.0f);  // a power of two: the scaled products round exactly as before
    const auto after = run(encoder, coords, features).features.download();
    ASSERT_EQ(before.size(), after.size());
    double norm = 0.0;
    for (size_t i = 0; i < before.size(); ++i) {
      EXPECT_EQ(after[i], 4.0f * before[i]) << i;
      norm += std::abs(before[i]);
    }
    EXPECT_GT(norm, 0.0) << "the check needs a non-zero output";
    EXPECT_THROW(encoder.scaleOutput(0.0f), InputError);
    EXPECT_THROW(encoder.scaleOutput(NAN), InputError);
  }
}

TEST_F(EncoderTest, SaveLoadRoundTrip) {
  const auto coords = randomVoxels(4, 0.4, 41);
  const auto features = test::randomFloats(coords.size() / 4 * 3, 42);
  Encoder saved(context(), smallConfig(1));
  const auto path = test::makeTempDir() / "encoder.llt";
  ops::saveModule(path, saved, {{"part", "encoder"}});

  Encoder loaded(context(), smallConfig(2));
  const auto want = run(saved, coords, features).features.download();
  EXPECT_NE(run(loaded, coords, features).features.download(), want);
  EXPECT_EQ(ops::loadModule(path, loaded).at("part"), "encoder");
  const auto got = run(loaded, coords, features).features.download();
  ASSERT_EQ(got.size(), want.size());
  EXPECT_EQ(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)), 0);

  EncoderConfig wider = smallConfig(2);
  wider.conv_planes[0] = 5;
  Encoder mismatched(context(), wider);
  EXPECT_THROW(ops::loadModule(path, mismatched), InputError);
}

}  // namespace
}  // namespace lightloc::model
