// The memory pose search on a synthetic memory of four places: the classifier's top class is the
// wrong place, and only the fallback over every class (chosen by map overlap) finds the right one.
#include "lightloc/localize/memory_pose_search.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <gtest/gtest.h>

#include <random>

namespace lightloc::localize {
namespace {

class MemoryPoseSearchTest : public test::GpuTest {};

constexpr uint32_t kClasses = 4;
constexpr int kPointsPerClass = 400;
constexpr uint64_t kChannels = 8;

struct Scene {
  model::SceneMemory memory;
  std::vector<float> descriptors;  // per stored point, as stored (rows x channels)
  std::vector<Eigen::Vector3f> points;
};

// Class c: 400 points in a 40 x 40 x 5 m block at x = 100 c; a random descriptor each.
Scene makeScene() {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Scene s;
  std::vector<float> coordinates;
  std::vector<uint32_t> classes;
  for (uint32_t c = 0; c < kClasses; ++c) {
    for (int i = 0; i < kPointsPerClass; ++i) {
      const Eigen::Vector3f p(100.0f * float(c) + 40.0f * u(rng), 40.0f * u(rng), 5.0f * u(rng));
      s.points.push_back(p);
      coordinates.insert(coordinates.end(), {p.x(), p.y(), p.z()});
      for (uint64_t k = 0; k < kChannels; ++k) s.descriptors.push_back(n(rng));
      classes.push_back(c);
    }
  }
  s.memory = model::SceneMemory::build(kChannels, kClasses, s.descriptors, coordinates, classes);
  return s;
}

struct Scan {
  std::vector<float> descriptors;
  Eigen::Matrix3Xd source;
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
};

// 150 of class `c`'s points seen from a pose, their descriptors slightly noisy.
Scan scanOf(const Scene& scene, uint32_t c) {
  Scan scan;
  scan.truth.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  scan.truth.translation() = Eigen::Vector3d(100.0 * c + 20.0, 20.0, 1.5);
  std::mt19937_64 rng(5);
  std::normal_distribution<float> n(0.0f, 0.05f);
  scan.source.resize(3, 150);
  for (int i = 0; i < 150; ++i) {
    const std::size_t row = c * kPointsPerClass + static_cast<std::size_t>(i) * 2;
    scan.source.col(i) = scan.truth.inverse() * scene.points[row].cast<double>();
    for (uint64_t k = 0; k < kChannels; ++k)
      scan.descriptors.push_back(scene.descriptors[row * kChannels + k] + n(rng));
  }
  return scan;
}

TEST_F(MemoryPoseSearchTest, FallbackFindsThePlaceTheClassifierMissedOnHostAndDevice) {
  const Scene scene = makeScene();
  const Scan scan = scanOf(scene, 2);
  // The classifier is sure of class 0; the true class 2 is the least probable.
  const std::vector<float> probabilities = {0.7f, 0.2f, 0.02f, 0.08f};
  for (const MemorySearchPlace place : {MemorySearchPlace::kHost, MemorySearchPlace::kDevice}) {
    SCOPED_TRACE(place == MemorySearchPlace::kHost ? "host" : "device");
    MemoryPoseOptions options;
    options.classes = 1;
    options.place = place;
    rt::Stream st = stream();
    const MemoryPose found = MemoryPoseSearch(context(), scene.memory, options)
                                 .solve(st, scan.descriptors, scan.source, probabilities, SolverConfig{});
    ASSERT_TRUE(found.estimate.ok) << found.estimate.failure;
    EXPECT_EQ(found.searched_class, 2u);
    EXPECT_EQ(found.classes_searched, kClasses);
    EXPECT_GT(found.map_overlap, 0.9);
    EXPECT_LT((found.estimate.pose.translation() - scan.truth.translation()).norm(), 0.1);

    // Without the fallback only class 0 is searched: its pose is elsewhere and lays little of the scan on the map.
    options.fallback_overlap = 0.0;
    const MemoryPose first = MemoryPoseSearch(context(), scene.memory, options)
                                 .solve(st, scan.descriptors, scan.source, probabilities, SolverConfig{});
    EXPECT_EQ(first.classes_searched, 1u);
    if (first.estimate.ok) {
      EXPECT_EQ(first.searched_class, 0u);
      EXPECT_LT(first.map_overlap, 0.5);
      EXPECT_GT((first.estimate.pose.translation() - scan.truth.translation()).norm(), 20.0);
    }
  }
}

TEST_F(MemoryPoseSearchTest, ConfidentFirstRoundStopsAndBadInputIsRefused) {
  const Scene scene = makeScene();
  const Scan scan = scanOf(scene, 1);
  const std::vector<float> probabilities = {0.1f, 0.6f, 0.2f, 0.1f};
  MemoryPoseOptions options;
  options.classes = 2;
  rt::Stream st = stream();
  const MemoryPoseSearch search(context(), scene.memory, options);
  const MemoryPose found = search.solve(st, scan.descriptors, scan.source, probabilities, SolverConfig{});
  ASSERT_TRUE(found.estimate.ok);
  EXPECT_EQ(found.searched_class, 1u);
  EXPECT_EQ(found.classes_searched, 2u);  // the true class was in the first round: no fallback
  EXPECT_THROW(search.solve(st, scan.descriptors, scan.source, {0.5f, 0.5f}, SolverConfig{}), Error);
  for (const auto bad :
       {MemoryPoseOptions{0, 0.5, 1.0}, MemoryPoseOptions{5, 1.5, 1.0}, MemoryPoseOptions{5, 0.5, -1.0}}) {
    EXPECT_THROW(validateMemoryPoseOptions(bad), InputError);
  }
}

}  // namespace
}  // namespace lightloc::localize
