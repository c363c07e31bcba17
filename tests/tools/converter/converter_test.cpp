// Round trip of tools/convert_checkpoint.py: make_fixture.py fabricates released-shape PyTorch
// checkpoints (fp16 heads, BatchNorm with non-trivial running statistics), converts them with
// BatchNorm kept and folded, and evaluates the released heads in PyTorch; here LightLocModel::load
// reads the converted files and our heads must reproduce PyTorch's outputs on the same inputs.
#include "lightloc/model/lightloc_model.h"

#include "ops/tensor/tensor_file.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace lightloc::model {
namespace {

namespace fs = std::filesystem;

// What the Python set-up step left behind (run once per test process).
struct Fixture {
  fs::path dir;
  int exit_code = -1;
  std::string log;
  ops::TensorFile reference;
};

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture out;
    out.dir = test::makeTempDir();
    const fs::path script = fs::path(LIGHTLOC_SOURCE_DIR) / "tests/tools/converter/make_fixture.py";
    const std::string command = std::string("'") + LIGHTLOC_TORCH_PYTHON + "' '" + script.string() + "' --out '" +
                                out.dir.string() + "' > '" + (out.dir / "log.txt").string() + "' 2>&1";
    const int status = std::system(command.c_str());
    out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    out.log = readText(out.dir / "log.txt");
    if (out.exit_code == 0) out.reference = ops::readTensorFile(out.dir / "reference.llt");
    return out;
  }();
  return f;
}

class ConverterTest : public test::GpuTest {
 protected:
  void SetUp() override {
    GpuTest::SetUp();
    ASSERT_EQ(fixture().exit_code, 0) << "make_fixture.py failed:\n" << fixture().log;
  }

  const ops::NamedTensor& reference(const std::string& name) { return fixture().reference.get(name, "reference.llt"); }
  const nlohmann::json& meta() { return fixture().reference.metadata; }

  std::unique_ptr<LightLocModel> loadVariant(const std::string& variant) {
    return LightLocModel::load(context(), fixture().dir / meta().at("models").at(variant).get<std::string>());
  }

  // Runs a head in inference mode on the reference input `input` and returns its output.
  std::vector<float> runHead(ops::Module& head, const std::string& input) {
    const ops::NamedTensor& x = reference(input);
    ops::Tensor device = ops::Tensor::fromHost(context(), input, x.shape[0], x.shape[1], x.floats());
    rt::Stream s = stream();
    const ops::Tensor& y = head.forward(s, device, {});
    s.submitAndWait();
    return y.download();
  }

  // The converted model's widths, mean, centres and both heads against PyTorch.
  void expectMatchesPyTorch(const std::string& variant) {
    SCOPED_TRACE(variant);
    std::unique_ptr<LightLocModel> model = loadVariant(variant);
    const ModelConfig& c = model->config();
    const auto planes = meta().at("conv_planes").get<std::vector<uint32_t>>();
    EXPECT_EQ(std::vector<uint32_t>(c.encoder.conv_planes.begin(), c.encoder.conv_planes.end()), planes);
    EXPECT_EQ(c.encoder.in_channels, 3u);
    EXPECT_EQ(c.classifier.in_features, planes[8]);
    EXPECT_EQ(c.classifier.hidden1, meta().at("hidden1").get<uint64_t>());
    EXPECT_EQ(c.classifier.hidden2, meta().at("hidden2").get<uint64_t>());
    EXPECT_EQ(c.classifier.classes, meta().at("classes").get<uint64_t>());
    EXPECT_EQ(c.regressor.channels, meta().at("channels").get<uint64_t>());
    EXPECT_EQ(c.regressor.hidden, meta().at("hidden").get<uint64_t>());
    EXPECT_EQ(c.regressor.head_blocks, meta().at("head_blocks").get<uint64_t>());
    EXPECT_FLOAT_EQ(c.voxels.voxel_size, 0.25f);
    EXPECT_TRUE(c.voxels.flip_z);
    const auto mean = meta().at("mean").get<std::vector<double>>();
    EXPECT_EQ(model->mean, Eigen::Vector3d(mean[0], mean[1], mean[2]));  // doubles survive exactly
    const auto centres = meta().at("centres").get<std::vector<std::vector<double>>>();
    ASSERT_EQ(model->centres.size(), centres.size());
    for (size_t i = 0; i < centres.size(); ++i) {
      EXPECT_EQ(model->centres[i], Eigen::Vector3d(centres[i][0], centres[i][1], centres[i][2])) << "centre " << i;
    }
    // PyTorch ran in float64 on the fp16 weights widened; ours are the same fp32 values, so only
    // fp32 arithmetic separates the two.
    test::expectClose(runHead(model->classifier(), "cls.input"), reference("cls.logits").floats(), 1e-4, 1e-5,
                      "logits");
    test::expectClose(runHead(model->regressor(), "reg.input"), reference("reg.xyz").floats(), 1e-4, 1e-5, "xyz");
  }
};

TEST_F(ConverterTest, KeptBatchNormHeadsMatchPyTorch) { expectMatchesPyTorch("kept"); }

TEST_F(ConverterTest, FoldedBatchNormHeadsMatchPyTorch) { expectMatchesPyTorch("folded"); }

TEST_F(ConverterTest, FoldedBatchNormIsAnExactIdentity) {
  std::unique_ptr<LightLocModel> model = loadVariant("folded");
  std::vector<ops::Parameter*> params = ops::parameters(model->classifier());
  std::vector<ops::ModuleBuffer> buffers;
  model->classifier().collectBuffers(buffers);
  ASSERT_EQ(buffers.size(), 4u);
  for (const ops::Parameter* p : params) {
    if (p->name.rfind("norm", 0) != 0) continue;
    const float want = p->name.ends_with(".weight") ? 1.0f : 0.0f;
    for (float v : p->value.download()) ASSERT_EQ(v, want) << p->name;
  }
  for (const ops::ModuleBuffer& b : buffers) {
    for (float v : b.value->download()) {
      if (b.name.ends_with("running_mean")) {
        ASSERT_EQ(v, 0.0f) << b.name;
      } else {
        // 1 / sqrt(var + eps) must be exactly 1 in fp32 for the layer to pass values through.
        ASSERT_EQ(v + 1e-5f, 1.0f) << b.name;
      }
    }
  }
}

TEST_F(ConverterTest, EncoderKeepsTheReleasedKernelLayout) {
  std::unique_ptr<LightLocModel> model = loadVariant("kept");
  Encoder& encoder = model->encoder();
  ASSERT_EQ(encoder.layers().size(), 11u);
  for (size_t i = 0; i < encoder.layers().size(); ++i) {
    const std::string name = encoder.layers()[i].name;
    SCOPED_TRACE(name);
    // [27, Cin, Cout] row-major is our (27 Cin) x Cout kernel: the values must be identical.
    EXPECT_EQ(encoder.kernelOf(i).value.download(), reference("released." + name + ".net.0.kernel").floats());
    EXPECT_EQ(encoder.biasOf(i).value.download(), reference("released." + name + ".net.0.bias").floats());
  }
}

}  // namespace
}  // namespace lightloc::model
