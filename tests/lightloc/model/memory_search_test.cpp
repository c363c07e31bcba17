// The device memory search against a double-precision brute force per class, on awkward shapes
// (no query, one query, odd channels, an empty class, projected memories, a subset of the classes,
// over 65,535 workgroups of queries), and its determinism.
#include "lightloc/model/memory_search.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace lightloc::model {
namespace {

class MemorySearchTest : public test::GpuTest {};

struct Stored {
  std::vector<float> descriptors, coordinates;
  std::vector<uint32_t> classes;
};

Stored randomStored(uint64_t rows, uint64_t channels, uint32_t classes, uint32_t empty_class, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Stored s;
  for (uint64_t i = 0; i < rows * channels; ++i) s.descriptors.push_back(n(rng));
  for (uint64_t i = 0; i < rows * 3; ++i) s.coordinates.push_back(50.0f * n(rng));
  for (uint64_t i = 0; i < rows; ++i) {
    uint32_t c = static_cast<uint32_t>(rng() % classes);
    if (c == empty_class) c = (c + 1) % classes;
    s.classes.push_back(c);
  }
  return s;
}

// Squared distance from (projected) query q to stored row r of the memory, in double.
double distance(const SceneMemory& memory, const std::vector<float>& queries, uint64_t q, uint64_t r) {
  double d = 0.0;
  for (uint64_t k = 0; k < memory.dims(); ++k) {
    const double x =
        double(memory.descriptors()(Eigen::Index(k), Eigen::Index(r))) - double(queries[q * memory.dims() + k]);
    d += x * x;
  }
  return d;
}

// `raw` queries have the encoder's channels; they are compared as the memory stores rows (projected).
void expectNearestPerClass(const SceneMemory& memory, const MemoryMatches& m, const std::vector<float>& raw,
                           const std::vector<uint32_t>& searched) {
  const std::vector<float> queries = memory.project(raw, m.queries);
  for (uint32_t c = 0; c < memory.classes(); ++c) {
    const uint64_t first = memory.classOffset(c), last = memory.classOffset(c + 1);
    const bool was_searched = std::find(searched.begin(), searched.end(), c) != searched.end();
    for (uint64_t q = 0; q < m.queries; ++q) {
      const int32_t row = m.rows[c * m.queries + q];
      if (!was_searched) {
        EXPECT_EQ(row, -1) << "class " << c << " was not searched";
        EXPECT_TRUE(std::isinf(m.scores[c * m.queries + q]));
        continue;
      }
      if (first == last) {
        EXPECT_EQ(row, -1) << "empty class " << c;
        continue;
      }
      ASSERT_GE(row, int32_t(first)) << "class " << c << " query " << q;
      ASSERT_LT(row, int32_t(last)) << "class " << c << " query " << q;
      double best = std::numeric_limits<double>::infinity();
      for (uint64_t r = first; r < last; ++r) best = std::min(best, distance(memory, queries, q, r));
      // fp32 scores: the chosen row is the nearest up to rounding of |q|^2-sized terms.
      const double got = distance(memory, queries, q, uint64_t(row));
      EXPECT_LE(got - best, 1e-4 * (1.0 + best)) << "class " << c << " query " << q;
      double q2 = 0.0;
      for (uint64_t k = 0; k < memory.dims(); ++k)
        q2 += double(queries[q * memory.dims() + k]) * queries[q * memory.dims() + k];
      EXPECT_NEAR(m.scores[c * m.queries + q], 0.5 * (q2 - got), 1e-4 * (1.0 + q2 + got));
    }
  }
}

TEST_F(MemorySearchTest, NearestRowOfEveryClassMatchesBruteForceOnAwkwardShapes) {
  struct Case {
    uint64_t rows, queries, channels;
    uint32_t classes, empty_class;
    uint64_t dims;       // PCA dims of the stored rows (0 = unprojected)
    uint32_t every = 1;  // search every `every`-th class only
  };
  for (const Case k :
       {Case{1, 1, 3, 1, 99, 0}, Case{9, 0, 5, 2, 99, 0}, Case{300, 257, 17, 5, 2, 0}, Case{200, 33, 256, 3, 99, 0},
        Case{64, 7, 9, 7, 0, 0, 2}, Case{300, 41, 17, 5, 99, 5, 3}, Case{150, 19, 64, 2, 99, 63}}) {
    SCOPED_TRACE(::testing::Message() << k.rows << " rows, " << k.queries << " queries, " << k.channels
                                      << " channels, dims " << k.dims << ", every " << k.every << " class");
    const Stored s = randomStored(k.rows, k.channels, k.classes, k.empty_class, k.rows + k.channels);
    const SceneMemory memory =
        SceneMemory::build(k.channels, k.classes, s.descriptors, s.coordinates, s.classes, k.dims);
    ASSERT_EQ(memory.dims(), k.dims ? k.dims : k.channels);
    const MemorySearch search(context(), memory);
    const std::vector<float> queries = test::randomFloats(k.queries * k.channels, 7, -2.0f, 2.0f);
    std::vector<uint32_t> searched;
    for (uint32_t c = k.classes; c-- > 0;) {  // in falling order: the order must not matter
      if (c % k.every == 0) searched.push_back(c);
    }
    rt::Stream st = stream();
    const MemoryMatches m = search.match(st, queries, k.queries, searched);
    ASSERT_EQ(m.rows.size(), k.classes * k.queries);
    expectNearestPerClass(memory, m, queries, searched);
    // Deterministic: the same input gives the same rows and scores, bit for bit.
    const MemoryMatches again = search.match(st, queries, k.queries, searched);
    EXPECT_EQ(again.rows, m.rows);
    EXPECT_EQ(again.scores, m.scores);
  }
}

TEST_F(MemorySearchTest, ManyQueriesPassTheWorkgroupLimit) {
  // 70,000 queries: more than 65,535 workgroups of the segment max over one row of output.
  const Stored s = randomStored(6, 3, 2, 99, 3);
  const SceneMemory memory = SceneMemory::build(3, 2, s.descriptors, s.coordinates, s.classes);
  const MemorySearch search(context(), memory);
  const uint64_t queries = 70000;
  const std::vector<float> q = test::randomFloats(queries * 3, 11, -2.0f, 2.0f);
  rt::Stream st = stream();
  const std::vector<uint32_t> both = {0, 1};
  const MemoryMatches m = search.match(st, q, queries, both);
  expectNearestPerClass(memory, m, q, both);
}

TEST_F(MemorySearchTest, CoordinatesScoresAndRefusals) {
  // Class 0: rows at descriptors (1,0) and (0,1); class 1: one row at (5,5); class 2 empty.
  const std::vector<float> d = {1, 0, 5, 5, 0, 1};
  const std::vector<float> c = {1, 1, 1, 2, 2, 2, 3, 3, 3};
  const SceneMemory memory = SceneMemory::build(2, 3, d, c, std::vector<uint32_t>{0, 1, 0});
  const MemorySearch search(context(), memory);
  rt::Stream st = stream();
  const std::vector<float> q = {0, 1, 1, 0};
  const std::vector<uint32_t> all = {0, 1, 2};
  const MemoryMatches m = search.match(st, q, 2, all);
  EXPECT_EQ(matchedCoordinates(memory, m, 0), (std::vector<float>{3, 3, 3, 1, 1, 1}));
  EXPECT_EQ(matchedCoordinates(memory, m, 1), (std::vector<float>{2, 2, 2, 2, 2, 2}));
  EXPECT_TRUE(std::isnan(matchedCoordinates(memory, m, 2)[0]));
  EXPECT_NEAR(m.scores[0], 0.5, 1e-6);    // an exact match: (|q|^2 - 0) / 2
  EXPECT_NEAR(m.scores[2], -20.0, 1e-5);  // class 1 for query 0: 5 - 25
  EXPECT_THROW(search.match(st, q, 3, all), Error);
  const std::vector<uint32_t> missing = {3};
  EXPECT_THROW(search.match(st, q, 2, missing), Error);
  EXPECT_THROW(matchedCoordinates(memory, m, 3), Error);
}

}  // namespace
}  // namespace lightloc::model
