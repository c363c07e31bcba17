// The tensor file: bit-exact round trips, atomic writes, and refusal of truncated, corrupt and
// foreign files with messages naming the file.
#include "ops/tensor/tensor_file.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <filesystem>
#include <fstream>
#include <iterator>

namespace lightloc::ops {
namespace {

using test::GpuTest;

TensorFile sampleFile() {
  TensorFile f;
  f.metadata = {{"model", "regressor"}, {"mean", {5735479.224087, 620014.4027078, -108.0131765}}};
  f.tensors.push_back(makeNamedTensor("fc1.weight", {3, 5}, test::randomFloats(15, 1)));
  f.tensors.push_back(makeNamedTensor("fc1.bias", {5}, test::randomFloats(5, 2)));
  f.tensors.push_back(makeNamedTensor("empty", {0, 7}, {}));
  return f;
}

std::vector<uint8_t> readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void writeBytes(const std::filesystem::path& p, const std::vector<uint8_t>& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

void expectRefused(const std::filesystem::path& p, const std::string& what) {
  try {
    readTensorFile(p);
    FAIL() << "expected " << what;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(TensorFileTest, RoundTripIsBitExactAndAtomic) {
  const auto dir = test::makeTempDir();
  const auto path = dir / "weights.llvk";
  const TensorFile f = sampleFile();
  writeTensorFile(path, f);
  const TensorFile g = readTensorFile(path);
  EXPECT_EQ(g.metadata, f.metadata);
  EXPECT_EQ(g.metadata["mean"][0].get<double>(), 5735479.224087);  // doubles survive: UTM-sized means
  ASSERT_EQ(g.tensors.size(), f.tensors.size());
  for (size_t i = 0; i < f.tensors.size(); ++i) {
    EXPECT_EQ(g.tensors[i].name, f.tensors[i].name);
    EXPECT_EQ(g.tensors[i].shape, f.tensors[i].shape);
    EXPECT_EQ(g.tensors[i].data, f.tensors[i].data);
  }
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path(), path) << "temporary file left behind";
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  EXPECT_THROW(g.get("missing.weight", path.string()), InputError);
}

TEST(TensorFileTest, TruncatedFilesAreRefused) {
  const auto dir = test::makeTempDir();
  const auto path = dir / "w.llvk";
  writeTensorFile(path, sampleFile());
  const auto bytes = readBytes(path);
  for (size_t keep : {size_t(0), size_t(5), size_t(8), size_t(20), bytes.size() / 2, bytes.size() - 1}) {
    SCOPED_TRACE(keep);
    writeBytes(path, std::vector<uint8_t>(bytes.begin(), bytes.begin() + static_cast<long>(keep)));
    EXPECT_THROW(readTensorFile(path), InputError);
  }
}

TEST(TensorFileTest, CorruptionForeignFilesAndVersionsAreRefused) {
  const auto dir = test::makeTempDir();
  const auto path = dir / "w.llvk";
  writeTensorFile(path, sampleFile());
  auto bytes = readBytes(path);
  auto corrupt = bytes;
  corrupt[corrupt.size() / 2] ^= 0x40;
  writeBytes(path, corrupt);
  expectRefused(path, "checksum mismatch");
  auto foreign = bytes;
  foreign[0] = 'P';
  writeBytes(path, foreign);
  expectRefused(path, "bad magic");
  auto future = bytes;
  future[8] = 9;
  writeBytes(path, future);
  expectRefused(path, "version 9");
  expectRefused(dir / "nope.llvk", "cannot open");
}

class TensorFileDeviceTest : public GpuTest {};

TEST_F(TensorFileDeviceTest, DeviceRoundTripAndShapeMismatch) {
  auto& ctx = context();
  auto values = test::randomFloats(7 * 9, 3);
  Tensor t = Tensor::fromHost(ctx, "layer.weight", 7, 9, values);
  NamedTensor h = toHost(t, "layer.weight");
  EXPECT_EQ(h.shape, (std::vector<uint64_t>{7, 9}));
  Tensor u(ctx, "copy", 7, 9);
  toDevice(h, u);
  EXPECT_EQ(u.download(), values);
  Tensor wrong(ctx, "wrong", 9, 7);
  try {
    toDevice(h, wrong, "model.llvk");
    FAIL() << "expected a shape error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("layer.weight"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("model.llvk"), std::string::npos) << e.what();
  }
  // A name read from a file reaches the message escaped and cut, never raw (terminal escapes).
  NamedTensor garbage = h;
  garbage.name = std::string("evil\x1b[31m\"name") + std::string(200, 'x');
  try {
    toDevice(garbage, wrong, "model.llvk");
    FAIL() << "expected a shape error";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\x1b'), std::string::npos) << message;
    EXPECT_NE(message.find("evil\\x1b[31m\\\"name"), std::string::npos) << message;
    EXPECT_EQ(message.find(std::string(100, 'x')), std::string::npos) << "the name is not cut: " << message;
  }
}

}  // namespace
}  // namespace lightloc::ops
