// The one-file model: bit-exact save/load round trip, inference outputs identical after reload,
// and refused files (truncated, corrupt, another kind, bad metadata).
#include "lightloc/model/lightloc_model.h"

#include "base/error.h"
#include "ops/tensor/tensor_file.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

namespace lightloc::model {
namespace {

using test::GpuTest;

ModelConfig tinyConfig() {
  EncoderConfig e;
  e.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
  e.seed = 3;
  ModelConfig c = ModelConfig::released(e, 4);
  c.classifier.hidden1 = 11;
  c.classifier.hidden2 = 6;
  c.regressor.seed = 5;
  c.coordinate_scale = 7.5f;
  return c;
}

std::vector<Eigen::Vector4f> scan(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-12.0f, 12.0f);
  std::vector<Eigen::Vector4f> p(2000);
  for (auto& q : p) q = Eigen::Vector4f(u(rng), u(rng), 0.2f * u(rng), 0);
  return p;
}

class LightLocModelTest : public GpuTest {
 protected:
  std::vector<float> coordinates(LightLocModel& model) {
    FrameBatch batch;
    batch.add(scan(1), nullptr, Eigen::Vector3d::Zero(), {}, model.config().voxels, "scan");
    rt::Stream s = stream();
    ops::sparse::CoordinateManager manager(context());
    const EncodedBatch encoded = encodeBatch(s, manager, model.encoder(), batch, model.config().voxels);
    const Prediction p = predict(s, model, encoded);
    s.submitAndWait();
    return p.coordinates.download();
  }
};

TEST_F(LightLocModelTest, SaveLoadRoundTripIsBitExact) {
  LightLocModel model(context(), tinyConfig());
  model.mean = Eigen::Vector3d(5735479.2240870, 620014.4027078, -108.0131765);
  for (size_t c = 0; c < model.centres.size(); ++c) model.centres[c] = Eigen::Vector3d(c, -2.0 * c, 0.5);
  const auto dir = test::makeTempDir();
  model.save(dir / "m.llt", {{"note", "test"}});
  const auto loaded = LightLocModel::load(context(), dir / "m.llt");
  EXPECT_EQ(loaded->mean, model.mean);
  EXPECT_EQ(loaded->centres, model.centres);
  EXPECT_EQ(loaded->config().toJson(), model.config().toJson());
  const ops::TensorFile a = ops::readTensorFile(dir / "m.llt");
  loaded->save(dir / "again.llt", {{"note", "test"}});
  const ops::TensorFile b = ops::readTensorFile(dir / "again.llt");
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (size_t i = 0; i < a.tensors.size(); ++i) {
    EXPECT_EQ(a.tensors[i].name, b.tensors[i].name);
    EXPECT_EQ(a.tensors[i].data, b.tensors[i].data) << a.tensors[i].name;
  }
  const std::vector<float> before = coordinates(model), after = coordinates(*loaded);
  ASSERT_FALSE(before.empty());
  EXPECT_EQ(before, after);
}

TEST_F(LightLocModelTest, CoordinateScaleMultipliesTheRegressorOutput) {
  ModelConfig unit = tinyConfig();
  unit.coordinate_scale = 1.0f;
  LightLocModel a(context(), unit), b(context(), tinyConfig());
  const std::vector<float> ya = coordinates(a), yb = coordinates(b);
  ASSERT_EQ(ya.size(), yb.size());
  for (size_t i = 0; i < ya.size(); ++i) EXPECT_NEAR(yb[i], 7.5f * ya[i], 1e-4f * (1 + std::abs(yb[i])));
}

TEST_F(LightLocModelTest, RefusesTruncatedCorruptAndForeignFiles) {
  LightLocModel model(context(), tinyConfig());
  const auto dir = test::makeTempDir();
  model.save(dir / "m.llt");
  const auto size = std::filesystem::file_size(dir / "m.llt");
  std::filesystem::copy_file(dir / "m.llt", dir / "short.llt");
  std::filesystem::resize_file(dir / "short.llt", size / 2);
  EXPECT_THROW(LightLocModel::load(context(), dir / "short.llt"), InputError);
  std::filesystem::copy_file(dir / "m.llt", dir / "flip.llt");
  {
    std::fstream f(dir / "flip.llt", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size - 9));
    f.put('\x5a');
  }
  EXPECT_THROW(LightLocModel::load(context(), dir / "flip.llt"), InputError);
  Encoder encoder(context(), tinyConfig().encoder);
  saveEncoder(dir / "enc.llt", encoder, {});
  try {
    LightLocModel::load(context(), dir / "enc.llt");
    FAIL() << "an encoder file loaded as a model";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("enc.llt"), std::string::npos);
  }
  ops::TensorFile file = ops::readTensorFile(dir / "m.llt");
  file.metadata["mean"] = {1.0, 2.0};
  ops::writeTensorFile(dir / "mean.llt", file);
  EXPECT_THROW(LightLocModel::load(context(), dir / "mean.llt"), InputError);
  EXPECT_THROW(LightLocModel::load(context(), dir / "missing.llt"), InputError);
}

// Issue 18: a CRC-valid file whose metadata asks for more than it stores (head_blocks = 1,000,000
// allocated 6 GB) is refused before anything is allocated, naming the field; so are NaN weights
// (naming the tensor), unknown config keys and a wrong dtype (said as such).
TEST_F(LightLocModelTest, RefusesMetadataAndWeightsThatDoNotFit) {
  LightLocModel model(context(), tinyConfig());
  const auto dir = test::makeTempDir();
  model.save(dir / "m.llt");
  const ops::TensorFile good = ops::readTensorFile(dir / "m.llt");
  auto refused = [&](const ops::TensorFile& file, std::initializer_list<std::string> parts) {
    ops::writeTensorFile(dir / "bad.llt", file);
    try {
      LightLocModel::load(context(), dir / "bad.llt");
      ADD_FAILURE() << "loaded; expected: " << *parts.begin();
    } catch (const InputError& e) {
      for (const std::string& part : parts) EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  for (uint64_t blocks : {uint64_t{10}, uint64_t{100}, uint64_t{1} << 40}) {
    ops::TensorFile file = good;
    file.metadata["config"]["regressor"]["head_blocks"] = blocks;
    refused(file, {"bad.llt", "head_blocks"});
  }
  ops::TensorFile wide = good;
  wide.metadata["config"]["classifier"]["hidden1"] = 1u << 30;
  refused(wide, {"bad.llt", "classifier.hidden1"});

  ops::TensorFile nan = good;
  ops::NamedTensor& weight = nan.tensors.back();
  const float not_a_number = std::nanf("");
  std::memcpy(weight.data.data() + 4, &not_a_number, 4);
  refused(nan, {"bad.llt", "'" + weight.name + "'", "NaN"});

  ops::TensorFile typo = good;
  typo.metadata["config"]["regressor"]["head_blokcs"] = 2;
  refused(typo, {"bad.llt", "config.regressor", "unknown field \"head_blokcs\""});

  ops::TensorFile ints = good;
  ints.tensors.back().dtype = ops::DType::I32;
  refused(ints, {"bad.llt", "'" + ints.tensors.back().name + "' has dtype i32, expected f32"});
}

TEST_F(LightLocModelTest, EncoderFilesRoundTripAndDescribeThemselves) {
  Encoder encoder(context(), tinyConfig().encoder);
  VoxelConfig voxels;
  voxels.voxel_size = 0.3f;
  const auto dir = test::makeTempDir();
  saveEncoder(dir / "enc.llt", encoder, voxels);
  const EncoderFileInfo info = readEncoderInfo(dir / "enc.llt");
  EXPECT_EQ(info.config.conv_planes, encoder.config().conv_planes);
  EXPECT_FLOAT_EQ(info.voxels.voxel_size, 0.3f);
  EncoderConfig other = tinyConfig().encoder;
  other.seed = 99;
  Encoder copy(context(), other);
  loadEncoderWeights(dir / "enc.llt", copy);
  EXPECT_EQ(copy.kernelOf(9).value.download(), encoder.kernelOf(9).value.download());
}

}  // namespace
}  // namespace lightloc::model
