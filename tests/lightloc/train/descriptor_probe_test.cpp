// The information probe on synthetic rows: each probe recovers what its features can express and
// nothing more, the nearest-descriptor probe never uses a row's own frame on the training set, and
// the scores are the L1, median and within-2 m share they claim.
#include "lightloc/train/descriptor_probe.h"

#include <gtest/gtest.h>

#include <random>

namespace lightloc::train {
namespace {

// Two classes; frame f of class c has the rigid map w = R_c p + t_f (t_f varies per frame), and
// each voxel's descriptor is a one-hot code of its world cell (so it identifies the place).
ProbeRows syntheticRows(uint32_t frames, uint32_t voxels, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> place(0, 15);
  ProbeRows rows;
  rows.channels = 16;
  for (uint32_t f = 0; f < frames; ++f) {
    const uint32_t c = f % 2;
    const Eigen::Matrix3d r = Eigen::AngleAxisd(c ? 1.0 : -0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d t(100.0 * c + 3.0 * f, -50.0 * c, 0.0);
    for (uint32_t v = 0; v < voxels; ++v) {
      const int k = place(rng);
      const Eigen::Vector3d w(10.0 * k + 200.0 * c, 5.0 * (k % 3), 0.0);  // the place's world point
      rows.frame.push_back(f);
      rows.true_class.push_back(c);
      rows.predicted_class.push_back(c);
      for (int d = 0; d < 16; ++d) rows.descriptor.push_back(d == k ? 1.0f : 0.0f);
      rows.lidar.push_back(r.transpose() * (w - t));
      rows.target.push_back(w);
      rows.model.push_back(w + Eigen::Vector3d(3.0, 0.0, 0.0));  // a regressor 3 m off in x
      for (uint64_t k2 = 0; k2 < ProbeRows::kContextChannels; ++k2) rows.context.push_back(float(k2 == uint64_t(k)));
    }
  }
  return rows;
}

const ProbeResult& find(const std::vector<ProbeResult>& results, const std::string& name) {
  for (const ProbeResult& r : results)
    if (r.name == name) return r;
  throw std::runtime_error("no probe " + name);
}

TEST(DescriptorProbe, EachProbeRecoversWhatItsFeaturesExpress) {
  const ProbeRows train = syntheticRows(12, 40, 1), test = syntheticRows(6, 40, 2);
  const std::vector<ProbeResult> results = runProbes(train, test, 2, 1e-6);
  // The descriptor identifies the world place: class x (1, descriptor) and the nearest descriptor
  // predict the target exactly, on training and test rows.
  EXPECT_LT(find(results, "class x (1, descriptor)").test.l1, 1e-3);
  EXPECT_LT(find(results, "nearest descriptor in class (memorisation)").test.l1, 1e-9);
  EXPECT_DOUBLE_EQ(find(results, "nearest descriptor in class (memorisation)").train.within_2m, 1.0);
  EXPECT_DOUBLE_EQ(find(results, "nearest occupancy context in class").test.within_2m, 1.0);
  // The LiDAR point alone cannot know the per-frame offset t_f: far from exact.
  EXPECT_GT(find(results, "class x (1, LiDAR point)").train.l1, 1.0);
  // Per-frame constants are the oracle floor of what one point per frame can do: far worse.
  EXPECT_GT(find(results, "per-frame constant (oracle)").test.l1, 10.0);
  // The model row scores the stored predictions: exactly 3 m off in x.
  const ProbeResult& model = find(results, "trained regressor (the model)");
  EXPECT_NEAR(model.test.l1, 3.0, 1e-9);
  EXPECT_NEAR(model.test.median_error, 3.0, 1e-9);
  EXPECT_EQ(model.test.within_2m, 0.0);
}

TEST(DescriptorProbe, NearestDescriptorOnTheTrainingSetSkipsTheRowsOwnFrame) {
  // One frame per class: with its own frame excluded nothing of the class remains to match, so the
  // probe must not report the trivial self-match (which would score 100 %).
  const ProbeRows train = syntheticRows(2, 30, 3);
  const std::vector<ProbeResult> results = runProbes(train, train, 2, 1e-6);
  EXPECT_LT(find(results, "nearest descriptor in class (memorisation)").train.within_2m, 0.5);
  EXPECT_DOUBLE_EQ(find(results, "nearest descriptor in class (memorisation)").test.within_2m, 1.0);
}

TEST(DescriptorProbe, ScoresAreL1MedianAndShareWithin2m) {
  const std::vector<Eigen::Vector3d> target = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  const std::vector<Eigen::Vector3d> predicted = {{1, 1, 0}, {0, 3, 0}, {0, 0, 0.5}};
  const ProbeScore s = scorePredictions(predicted, target);
  EXPECT_NEAR(s.l1, (2.0 + 3.0 + 0.5) / 3.0, 1e-12);
  EXPECT_NEAR(s.median_error, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(s.within_2m, 2.0 / 3.0, 1e-12);
}

}  // namespace
}  // namespace lightloc::train
