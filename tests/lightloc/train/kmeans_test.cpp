// Tests of the k-means label generation (flat and hierarchical) used by SCG.
#include "lightloc/train/kmeans.h"

#include "base/error.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>

namespace lightloc::train {
namespace {

struct Blobs {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> truth;
  std::vector<Eigen::Vector3d> means;
};

// `per_cluster` points around each of `centres` with isotropic noise `sigma`.
Blobs makeBlobs(const std::vector<Eigen::Vector3d>& centres, int per_cluster, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Blobs blobs;
  for (int c = 0; c < static_cast<int>(centres.size()); ++c) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i = 0; i < per_cluster; ++i) {
      const Eigen::Vector3d p = centres[c] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      blobs.points.push_back(p);
      blobs.truth.push_back(c);
      sum += p;
    }
    blobs.means.push_back(sum / per_cluster);
  }
  return blobs;
}

std::vector<Eigen::Vector3d> fiveCentres() {
  return {{0, 0, 0}, {100, 0, 1}, {0, 100, -1}, {100, 100, 2}, {50, 200, 0}};
}

// True when labels equal truth up to a relabelling (a bijection between the label sets).
bool samePartition(const std::vector<int>& labels, const std::vector<int>& truth) {
  std::map<int, int> forward, backward;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    auto [f, f_new] = forward.emplace(truth[i], labels[i]);
    auto [b, b_new] = backward.emplace(labels[i], truth[i]);
    if (f->second != labels[i] || b->second != truth[i]) return false;
  }
  return true;
}

TEST(KMeans, RecoversWellSeparatedClusters) {
  const Blobs blobs = makeBlobs(fiveCentres(), 60, 2.0, 7);
  const Clustering result = kmeans(blobs.points, 5);
  ASSERT_EQ(result.centres.rows(), 5);
  ASSERT_EQ(result.labels.size(), blobs.points.size());
  EXPECT_TRUE(samePartition(result.labels, blobs.truth));
  // Each fitted centre is the mean of its true cluster, and the inertia is the within-cluster sum.
  double expected_inertia = 0.0;
  for (std::size_t i = 0; i < blobs.points.size(); ++i) {
    const int c = result.labels[i];
    EXPECT_LT((result.centres.row(c).transpose() - blobs.means[blobs.truth[i]]).norm(), 1e-9);
    expected_inertia += (blobs.points[i] - blobs.means[blobs.truth[i]]).squaredNorm();
  }
  EXPECT_NEAR(result.inertia, expected_inertia, 1e-6 * expected_inertia);
}

TEST(KMeans, IsDeterministicForASeed) {
  const Blobs blobs = makeBlobs(fiveCentres(), 40, 30.0, 3);  // Overlapping: the result depends on the draws.
  KMeansOptions options;
  options.seed = 42;
  const Clustering a = kmeans(blobs.points, 7, options);
  const Clustering b = kmeans(blobs.points, 7, options);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.centres, b.centres);
  EXPECT_EQ(a.inertia, b.inertia);
}

TEST(KMeans, MoreRestartsNeverIncreaseInertia) {
  const Blobs blobs = makeBlobs(fiveCentres(), 40, 30.0, 5);
  KMeansOptions one;
  one.n_init = 1;
  KMeansOptions ten;  // Same seed: its first restart is the single restart above.
  const Clustering single = kmeans(blobs.points, 8, one);
  const Clustering best = kmeans(blobs.points, 8, ten);
  EXPECT_LE(best.inertia, single.inertia);
}

TEST(KMeans, UtmOffsetOnlyShiftsTheCentres) {
  const Blobs blobs = makeBlobs(fiveCentres(), 30, 2.0, 11);
  const Eigen::Vector3d offset(619000.0, 5736000.0, 110.0);
  std::vector<Eigen::Vector3d> shifted = blobs.points;
  for (auto& p : shifted) p += offset;
  const Clustering local = kmeans(blobs.points, 5);
  const Clustering utm = kmeans(shifted, 5);
  EXPECT_TRUE(samePartition(utm.labels, blobs.truth));
  EXPECT_TRUE(samePartition(utm.labels, local.labels));
  for (int c = 0; c < 5; ++c) {
    const int match = local.labels[std::find(utm.labels.begin(), utm.labels.end(), c) - utm.labels.begin()];
    EXPECT_LT((utm.centres.row(c) - local.centres.row(match) - offset.transpose()).norm(), 1e-6);
  }
}

TEST(KMeans, XyLabelsIgnoreHeightButXyzLabelsDoNot) {
  Eigen::MatrixX3d centres(2, 3);
  centres << 0, 0, 0,  //
      3, 0, 10;
  const Eigen::Vector3d p(2.0, 0.0, 0.0);  // Nearer to centre 1 in x-y, nearer to centre 0 in 3-D.
  EXPECT_EQ(nearestCentre(centres, p, LabelMetric::kXY), 1);
  EXPECT_EQ(nearestCentre(centres, p, LabelMetric::kXYZ), 0);
  EXPECT_EQ(nearestCentre(centres, Eigen::Vector3d(1.5, 0, 5)), 0);  // Exact tie in x-y: lowest index.
}

TEST(KMeans, LabelsAreNearestCentreUnderTheChosenMetric) {
  const Blobs blobs = makeBlobs(fiveCentres(), 40, 40.0, 9);
  for (LabelMetric metric : {LabelMetric::kXY, LabelMetric::kXYZ}) {
    KMeansOptions options;
    options.label_metric = metric;
    const Clustering result = kmeans(blobs.points, 6, options);
    EXPECT_EQ(result.labels, assignLabels(result.centres, blobs.points, metric));
  }
}

TEST(KMeans, DuplicatePointsWithKEqualToN) {
  const std::vector<Eigen::Vector3d> points = {{1, 1, 1}, {1, 1, 1}, {5, 5, 5}};
  const Clustering result = kmeans(points, 3);
  EXPECT_TRUE(result.centres.allFinite());
  EXPECT_EQ(result.labels[0], result.labels[1]);
  EXPECT_NE(result.labels[0], result.labels[2]);
  EXPECT_NEAR(result.inertia, 0.0, 1e-12);
}

TEST(KMeans, RejectsBadInput) {
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  using ::testing::HasSubstr;
  const auto message = [&](auto&& call) {
    try {
      call();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no InputError");
  };
  KMeansOptions named;
  named.what = "train/poses.h5";
  EXPECT_THAT(message([&] { kmeans(points, 0, named); }), HasSubstr("train/poses.h5"));
  EXPECT_THAT(message([&] { kmeans(points, 0, named); }), HasSubstr("k = 0"));
  EXPECT_THAT(message([&] { kmeans(points, 4); }), HasSubstr("exceeds the number of points (3)"));
  std::vector<Eigen::Vector3d> bad = points;
  bad[1].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(message([&] { kmeans(bad, 2); }), HasSubstr("point 1 is not finite"));
  bad[1].y() = std::numeric_limits<double>::infinity();
  EXPECT_THAT(message([&] { kmeans(bad, 2); }), HasSubstr("point 1 is not finite"));
  KMeansOptions no_init;
  no_init.n_init = 0;
  EXPECT_THAT(message([&] { kmeans(points, 2, no_init); }), HasSubstr("n_init"));
  EXPECT_THAT(message([&] { kmeansHierarchical(points, 2, 0); }), HasSubstr("k2 = 0"));
  EXPECT_THAT(message([&] { kmeansHierarchical(points, 5, 2); }), HasSubstr("exceeds"));
  EXPECT_THAT(message([&] { nearestCentre(Eigen::MatrixX3d(0, 3), points[0]); }), HasSubstr("no centres"));
}

TEST(KMeansHierarchical, SizesAndFlatLabelConsistency) {
  const Blobs blobs = makeBlobs(fiveCentres(), 80, 8.0, 13);
  const int k1 = 5, k2 = 4;
  const HierarchicalClustering h = kmeansHierarchical(blobs.points, k1, k2);
  EXPECT_EQ(h.k1, k1);
  EXPECT_EQ(h.k2, k2);
  ASSERT_EQ(h.level1_centres.rows(), k1);
  ASSERT_EQ(h.centres.rows(), k1 * k2);
  ASSERT_EQ(h.labels.size(), blobs.points.size());
  EXPECT_EQ(h.labels, assignLabels(h.centres, blobs.points));
  std::set<int> used;
  for (std::size_t i = 0; i < blobs.points.size(); ++i) {
    EXPECT_EQ(h.labels[i], h.level1_labels[i] * k2 + h.level2_labels[i]);
    EXPECT_GE(h.level2_labels[i], 0);
    EXPECT_LT(h.level2_labels[i], k2);
    used.insert(h.labels[i]);
  }
  EXPECT_EQ(used.size(), static_cast<std::size_t>(k1 * k2));  // Big clusters: every fine centre is used.
  // Well separated level 1: the coarse label is the true blob up to permutation, and each fine
  // centre lies inside its coarse cluster.
  EXPECT_TRUE(samePartition(h.level1_labels, blobs.truth));
  for (int l1 = 0; l1 < k1; ++l1) {
    for (int l2 = 0; l2 < k2; ++l2) {
      EXPECT_LT((h.centres.row(l1 * k2 + l2) - h.level1_centres.row(l1)).norm(), 40.0);
    }
  }
  const HierarchicalClustering again = kmeansHierarchical(blobs.points, k1, k2);
  EXPECT_EQ(again.labels, h.labels);
  EXPECT_EQ(again.centres, h.centres);
}

TEST(KMeansHierarchical, SmallClusterRepeatsItsCentresAndLeavesRepeatsUnused) {
  // Cluster A has 30 points, cluster B only 2 distinct ones: B gets 2 real centres and 2 repeats.
  Blobs blobs = makeBlobs({{0, 0, 0}}, 30, 3.0, 17);
  blobs.points.push_back({500, 0, 0});
  blobs.points.push_back({510, 0, 0});
  const HierarchicalClustering h = kmeansHierarchical(blobs.points, 2, 4);
  const int small = h.level1_labels.back();
  ASSERT_EQ(h.level1_labels[blobs.points.size() - 2], small);
  const Eigen::Index base = small * 4;
  EXPECT_NE(h.centres.row(base), h.centres.row(base + 1));
  EXPECT_EQ(h.centres.row(base + 2), h.centres.row(base + 0));
  EXPECT_EQ(h.centres.row(base + 3), h.centres.row(base + 1));
  for (int label : h.labels) {
    EXPECT_NE(label, base + 2);
    EXPECT_NE(label, base + 3);
  }
  EXPECT_NE(h.labels.back(), h.labels[blobs.points.size() - 2]);
}

}  // namespace
}  // namespace lightloc::train
