// The scene memory: nearest-descriptor lookup against a double-precision brute force on awkward
// shapes (one stored row, no query, more queries than a block, an empty class), ties, refused
// input, and the model-file round trip of a memory-regressor model.
#include "lightloc/model/scene_memory.h"

#include "base/error.h"
#include "lightloc/model/lightloc_model.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>

namespace lightloc::model {
namespace {

struct Rows {
  std::vector<float> descriptors, coordinates;
  std::vector<uint32_t> classes;
};

Rows randomRows(uint64_t rows, uint64_t channels, uint32_t classes, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Rows r;
  for (uint64_t i = 0; i < rows * channels; ++i) r.descriptors.push_back(n(rng));
  for (uint64_t i = 0; i < rows * 3; ++i) r.coordinates.push_back(100.0f * n(rng));
  for (uint64_t i = 0; i < rows; ++i) r.classes.push_back(static_cast<uint32_t>(rng() % classes));
  return r;
}

// The coordinate of the nearest row of `cls` (all rows if it has none), in double.
std::vector<float> bruteForce(const Rows& stored, uint64_t channels, const std::vector<float>& queries, uint32_t cls) {
  bool any = false;
  for (uint32_t c : stored.classes) any |= c == cls;
  std::vector<float> out;
  for (size_t q = 0; q < queries.size() / channels; ++q) {
    double best = std::numeric_limits<double>::infinity();
    size_t best_row = 0;
    for (size_t r = 0; r < stored.classes.size(); ++r) {
      if (any && stored.classes[r] != cls) continue;
      double d = 0.0;
      for (uint64_t k = 0; k < channels; ++k) {
        const double x = double(stored.descriptors[r * channels + k]) - double(queries[q * channels + k]);
        d += x * x;
      }
      if (d < best) {
        best = d;
        best_row = r;
      }
    }
    for (int k = 0; k < 3; ++k) out.push_back(stored.coordinates[3 * best_row + size_t(k)]);
  }
  return out;
}

TEST(SceneMemory, LookupMatchesBruteForceOnAwkwardShapes) {
  for (const auto& [rows, queries, channels, classes] : {std::tuple<uint64_t, uint64_t, uint64_t, uint32_t>{1, 1, 3, 1},
                                                         {7, 0, 5, 2},
                                                         {500, 301, 17, 4},
                                                         {64, 513, 9, 7}}) {
    const Rows stored = randomRows(rows, channels, classes, rows + queries);
    const SceneMemory memory =
        SceneMemory::build(channels, classes, stored.descriptors, stored.coordinates, stored.classes);
    ASSERT_EQ(memory.rows(), rows);
    const Rows query = randomRows(queries, channels, 1, 99);
    for (uint32_t c = 0; c < classes; ++c) {
      SCOPED_TRACE(::testing::Message() << rows << " rows, " << queries << " queries, class " << c);
      EXPECT_EQ(memory.lookup(query.descriptors, queries, c), bruteForce(stored, channels, query.descriptors, c));
    }
  }
}

TEST(SceneMemory, EmptyClassSearchesEverythingAndTiesGoToTheFirstRow) {
  // Rows 0 and 2 are identical descriptors of class 1; class 0 has none.
  const std::vector<float> d = {1, 0, 5, 5, 1, 0};
  const std::vector<float> c = {1, 1, 1, 2, 2, 2, 3, 3, 3};
  const SceneMemory memory = SceneMemory::build(2, 3, d, c, std::vector<uint32_t>{1, 2, 1});
  const std::vector<float> q = {1, 0};
  EXPECT_EQ(memory.lookup(q, 1, 1), (std::vector<float>{1, 1, 1}));
  EXPECT_EQ(memory.lookup(q, 1, 0), (std::vector<float>{1, 1, 1}));  // no row of class 0: all rows
  EXPECT_EQ(memory.lookup(q, 1, 2), (std::vector<float>{2, 2, 2}));
  EXPECT_EQ(memory.lookup(q, 1, 2), memory.lookup(q, 1, 2));  // deterministic
}

TEST(SceneMemory, ProjectionKeepsTheNearestRowOfDescriptorsInASubspace) {
  // Descriptors in a 3-D subspace of 16 channels (plus a constant offset): their 3 principal axes
  // span it, so projected distances equal the full ones and every lookup agrees.
  const uint64_t channels = 16, rows = 400, queries = 97;
  std::mt19937_64 rng(3);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Eigen::MatrixXf basis(channels, 3);
  for (Eigen::Index i = 0; i < basis.size(); ++i) basis.data()[i] = n(rng);
  auto inSubspace = [&](uint64_t count) {
    std::vector<float> out;
    for (uint64_t r = 0; r < count; ++r) {
      const Eigen::VectorXf v =
          basis * Eigen::Vector3f(n(rng), n(rng), n(rng)) + Eigen::VectorXf::Constant(channels, 0.7f);
      out.insert(out.end(), v.data(), v.data() + channels);
    }
    return out;
  };
  Rows stored = randomRows(rows, channels, 3, 4);
  stored.descriptors = inSubspace(rows);
  const std::vector<float> q = inSubspace(queries);
  const SceneMemory full = SceneMemory::build(channels, 3, stored.descriptors, stored.coordinates, stored.classes);
  const SceneMemory projected =
      SceneMemory::build(channels, 3, stored.descriptors, stored.coordinates, stored.classes, 3);
  ASSERT_EQ(projected.dims(), 3u);
  ASSERT_EQ(projected.channels(), channels);
  const Eigen::MatrixXf gram = projected.projection().transpose() * projected.projection();
  EXPECT_TRUE(gram.isApprox(Eigen::MatrixXf::Identity(3, 3), 1e-5f));  // orthonormal axes
  for (uint32_t c = 0; c < 3; ++c) EXPECT_EQ(projected.lookup(q, queries, c), full.lookup(q, queries, c)) << c;
  // Deterministic, and 0 or dims >= channels store the descriptors as given.
  const SceneMemory again = SceneMemory::build(channels, 3, stored.descriptors, stored.coordinates, stored.classes, 3);
  EXPECT_EQ(again.projection(), projected.projection());
  EXPECT_EQ(SceneMemory::build(channels, 3, stored.descriptors, stored.coordinates, stored.classes, 16).dims(), 16u);
  EXPECT_EQ(
      SceneMemory::build(channels, 3, stored.descriptors, stored.coordinates, stored.classes, 0).projection().size(),
      0);
  // A subspace of too few dims loses the nearest row somewhere (the test can fail).
  const SceneMemory flat = SceneMemory::build(channels, 3, stored.descriptors, stored.coordinates, stored.classes, 1);
  EXPECT_NE(flat.lookup(q, queries, 0), full.lookup(q, queries, 0));
}

TEST(SceneMemory, RefusesBadInput) {
  const std::vector<float> d = {1, 2}, c = {1, 2, 3};
  EXPECT_THROW(SceneMemory::build(2, 1, d, c, std::vector<uint32_t>{1}), InputError);  // class 1 of 1
  EXPECT_THROW(SceneMemory::build(3, 1, d, c, std::vector<uint32_t>{0}), InputError);  // sizes
  const std::vector<float> nan = {1, std::nanf("")};
  EXPECT_THROW(SceneMemory::build(2, 1, nan, c, std::vector<uint32_t>{0}), InputError);
  EXPECT_THROW(SceneMemory().lookup(d, 1, 0), Error);
}

class SceneMemoryModelTest : public test::GpuTest {};

TEST_F(SceneMemoryModelTest, MemoryModelsRoundTripAndRefuseInconsistentMemories) {
  EncoderConfig encoder;
  encoder.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
  ModelConfig config = ModelConfig::released(encoder, 3);
  config.regressor_kind = RegressorKind::kMemory;
  LightLocModel model(context(), config);
  const std::filesystem::path dir = test::makeTempDir();
  EXPECT_THROW(model.save(dir / "empty.llt"), Error);  // a memory model needs its memory
  const Rows stored = randomRows(40, 9, 3, 5);
  model.memory = SceneMemory::build(9, 3, stored.descriptors, stored.coordinates, stored.classes);
  model.save(dir / "m.llt");
  const auto loaded = LightLocModel::load(context(), dir / "m.llt");
  EXPECT_EQ(loaded->config().regressor_kind, RegressorKind::kMemory);
  ASSERT_EQ(loaded->memory.rows(), 40u);
  const Rows query = randomRows(11, 9, 1, 6);
  for (uint32_t c = 0; c < 3; ++c)
    EXPECT_EQ(loaded->memory.lookup(query.descriptors, 11, c), model.memory.lookup(query.descriptors, 11, c));

  // A projected memory round-trips with its axes.
  model.memory = SceneMemory::build(9, 3, stored.descriptors, stored.coordinates, stored.classes, 4);
  model.save(dir / "p.llt");
  const auto projected = LightLocModel::load(context(), dir / "p.llt");
  EXPECT_EQ(projected->memory.dims(), 4u);
  EXPECT_EQ(projected->memory.projection(), model.memory.projection());
  for (uint32_t c = 0; c < 3; ++c)
    EXPECT_EQ(projected->memory.lookup(query.descriptors, 11, c), model.memory.lookup(query.descriptors, 11, c));
  ops::TensorFile wide = ops::readTensorFile(dir / "p.llt");
  wide.metadata["memory"]["dims"] = 10;  // more than the encoder's 9 channels
  ops::writeTensorFile(dir / "wide.llt", wide);
  EXPECT_THROW(LightLocModel::load(context(), dir / "wide.llt"), InputError);

  // Class offsets that do not rise from 0 to the row count are refused.
  ops::TensorFile file = ops::readTensorFile(dir / "m.llt");
  file.metadata["memory"]["class_offsets"] = {0, 50, 20, 40};
  ops::writeTensorFile(dir / "bad.llt", file);
  EXPECT_THROW(LightLocModel::load(context(), dir / "bad.llt"), InputError);
}

}  // namespace
}  // namespace lightloc::model
