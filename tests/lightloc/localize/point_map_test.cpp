// The point map's overlap score against a brute force, and what it is for: the true pose of a
// scan lays it onto the map, a shifted or turned one does not.
#include "lightloc/localize/point_map.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace lightloc::localize {
namespace {

Eigen::Matrix3Xf randomCloud(int n, double extent, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(float(-extent), float(extent));
  Eigen::Matrix3Xf out(3, n);
  for (int i = 0; i < n; ++i) out.col(i) = Eigen::Vector3f(u(rng), u(rng), 0.2f * u(rng));
  return out;
}

double bruteOverlap(const Eigen::Matrix3Xf& map, const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& pose,
                    double r) {
  if (points.cols() == 0 || map.cols() == 0) return 0.0;
  int near = 0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d p = pose * Eigen::Vector3d(points.col(i));
    bool hit = false;
    for (Eigen::Index j = 0; j < map.cols() && !hit; ++j) hit = (map.col(j).cast<double>() - p).squaredNorm() <= r * r;
    near += hit ? 1 : 0;
  }
  return double(near) / double(points.cols());
}

TEST(PointMap, OverlapMatchesBruteForceIncludingNegativeCellsAndEdges) {
  const Eigen::Matrix3Xf map = randomCloud(500, 40.0, 1);
  const Eigen::Matrix3Xd points = randomCloud(300, 45.0, 2).cast<double>();
  for (const double r : {0.5, 1.0, 3.0}) {
    const PointMap m(map, r);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(-1.7, 2.2, 0.1);
    EXPECT_DOUBLE_EQ(m.overlap(points, pose), bruteOverlap(map, points, pose, r)) << r;
  }
  EXPECT_EQ(PointMap(map, 1.0).overlap(Eigen::Matrix3Xd(3, 0), Eigen::Isometry3d::Identity()), 0.0);
  EXPECT_EQ(PointMap(Eigen::Matrix3Xf(3, 0), 1.0).overlap(points, Eigen::Isometry3d::Identity()), 0.0);
}

TEST(PointMap, TheTruePoseOverlapsAndAWrongOneDoesNot) {
  // The map is a scene; the scan is part of it seen from a pose, with 0.2 m noise.
  const Eigen::Matrix3Xf map = randomCloud(4000, 60.0, 3);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() = Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(5, -3, 0);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0.0, 0.2);
  Eigen::Matrix3Xd scan(3, 400);
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d w = map.col(i * 7).cast<double>() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    scan.col(i) = truth.inverse() * w;
  }
  const PointMap m(map, 1.0);
  Eigen::Isometry3d shifted = truth;
  shifted.translation() += Eigen::Vector3d(20, 0, 0);
  Eigen::Isometry3d turned = truth;
  turned.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix() * truth.linear();
  EXPECT_GT(m.overlap(scan, truth), 0.95);
  EXPECT_LT(m.overlap(scan, shifted), 0.6);
  EXPECT_LT(m.overlap(scan, turned), 0.6);
}

TEST(PointMap, RefusesBadInput) {
  const Eigen::Matrix3Xf map = randomCloud(5, 1.0, 5);
  EXPECT_THROW(PointMap(map, 0.0), InputError);
  EXPECT_THROW(PointMap(map, std::nan("")), InputError);
  Eigen::Matrix3Xf bad = map;
  bad(1, 2) = std::nanf("");
  EXPECT_THROW(PointMap(bad, 1.0), InputError);
  // A pose far outside the map (or non-finite) overlaps nothing and does not wrap onto the map.
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(2097152.0, 0, 0);  // one full wrap of the 21-bit cell key at 1 m
  EXPECT_EQ(PointMap(map, 1.0).overlap(map.cast<double>(), far), 0.0);
}

}  // namespace
}  // namespace lightloc::localize
