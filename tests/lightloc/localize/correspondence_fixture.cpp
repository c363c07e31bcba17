// Synthetic correspondence generator for the solver tests.
#include "tests/lightloc/localize/correspondence_fixture.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <vector>

namespace lightloc::localize::test {

Eigen::Isometry3d samplePose(const Eigen::Vector3d& translation) {
  const double deg = std::numbers::pi / 180.0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() =
      (Eigen::AngleAxisd(37.0 * deg, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(-3.0 * deg, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(2.0 * deg, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  pose.translation() = translation;
  return pose;
}

SyntheticCorrespondences makeCorrespondences(Eigen::Index count, double outlier_ratio, double noise_sigma,
                                             const Eigen::Isometry3d& pose, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> horizontal(-40.0, 40.0), vertical(-2.0, 8.0);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  const auto outliers = static_cast<Eigen::Index>(std::llround(outlier_ratio * static_cast<double>(count)));
  std::vector<Eigen::Index> order(static_cast<std::size_t>(count));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::shuffle(order.begin(), order.end(), rng);

  SyntheticCorrespondences data;
  data.pose = pose;
  data.inliers = count - outliers;
  data.source.resize(3, count);
  data.target.resize(3, count);
  for (Eigen::Index k = 0; k < count; ++k) {
    const Eigen::Index column = order[static_cast<std::size_t>(k)];
    const Eigen::Vector3d lidar(horizontal(rng), horizontal(rng), vertical(rng));
    data.source.col(column) = lidar;
    if (k < data.inliers) {
      data.target.col(column) = pose * lidar + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    } else {
      data.target.col(column) = pose * Eigen::Vector3d(horizontal(rng), horizontal(rng), vertical(rng));
    }
  }
  return data;
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / std::numbers::pi;
}

}  // namespace lightloc::localize::test
