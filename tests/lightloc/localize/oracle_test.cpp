// Degrading the oracle's scene coordinates: exact when off, the requested share of outliers taken
// from the frame's own other points, Gaussian noise of the requested size, the constant
// predictor, repeatable draws, refused options.
#include "lightloc/localize/oracle.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

namespace lightloc::localize {
namespace {

Eigen::Matrix3Xd cloud(Eigen::Index n) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  Eigen::Matrix3Xd points(3, n);
  for (Eigen::Index c = 0; c < n; ++c)
    for (int k = 0; k < 3; ++k) points(k, c) = u(rng);
  return points;
}

TEST(Oracle, OffIsExactAndEmptyIsFine) {
  const Eigen::Matrix3Xd truth = cloud(101);
  Eigen::Matrix3Xd c = truth;
  degradeOracle(c, {}, 7);
  EXPECT_EQ(c, truth);
  Eigen::Matrix3Xd empty(3, 0);
  degradeOracle(empty, {0.5, 0.5, false, 1}, 0);
  EXPECT_EQ(empty.cols(), 0);
}

TEST(Oracle, OutliersAreTheRequestedShareOfOtherPointsOfTheFrame) {
  const Eigen::Matrix3Xd truth = cloud(1001);
  for (const double fraction : {0.0, 0.5, 0.9, 1.0}) {
    Eigen::Matrix3Xd c = truth;
    degradeOracle(c, {0.0, fraction, false, 5}, 3);
    int moved = 0;
    for (Eigen::Index i = 0; i < c.cols(); ++i) {
      if (c.col(i) == truth.col(i)) continue;
      ++moved;
      bool from_frame = false;  // an outlier is some other voxel's true coordinate
      for (Eigen::Index j = 0; j < truth.cols() && !from_frame; ++j) from_frame = j != i && c.col(i) == truth.col(j);
      EXPECT_TRUE(from_frame) << "voxel " << i;
    }
    EXPECT_EQ(moved, std::lround(fraction * 1001.0)) << "fraction " << fraction;
  }
}

TEST(Oracle, NoiseHasTheRequestedSigmaAndDrawsRepeat) {
  const Eigen::Matrix3Xd truth = cloud(20000);
  Eigen::Matrix3Xd a = truth, b = truth, other_frame = truth;
  degradeOracle(a, {1.5, 0.0, false, 9}, 4);
  degradeOracle(b, {1.5, 0.0, false, 9}, 4);
  degradeOracle(other_frame, {1.5, 0.0, false, 9}, 5);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, other_frame);
  const Eigen::ArrayXXd d = (a - truth).array();
  EXPECT_NEAR(std::sqrt(d.square().mean()), 1.5, 0.03);
  EXPECT_NEAR(d.mean(), 0.0, 0.03);
}

TEST(Oracle, ConstantGivesEveryVoxelTheFrameMean) {
  const Eigen::Matrix3Xd truth = cloud(50);
  Eigen::Matrix3Xd c = truth;
  degradeOracle(c, {0.0, 0.0, true, 0}, 0);
  for (Eigen::Index i = 0; i < c.cols(); ++i) EXPECT_LT((c.col(i) - truth.rowwise().mean()).norm(), 1e-12);
}

TEST(Oracle, RefusesBadOptions) {
  Eigen::Matrix3Xd c = cloud(3);
  EXPECT_THROW(degradeOracle(c, {-1.0, 0.0, false, 0}, 0), InputError);
  EXPECT_THROW(degradeOracle(c, {NAN, 0.0, false, 0}, 0), InputError);
  EXPECT_THROW(degradeOracle(c, {0.0, 1.5, false, 0}, 0), InputError);
  EXPECT_THROW(validateOracle({0.0, NAN, false, 0}), InputError);
}

}  // namespace
}  // namespace lightloc::localize
