// fitRigid / spansPlane against hand-computed alignments.
#include "lightloc/localize/rigid_fit.h"
#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace lightloc::localize {
namespace {

Eigen::Matrix3Xd tetrahedron() {
  Eigen::Matrix3Xd points(3, 4);
  points << 0, 1, 0, 0,  //
      0, 0, 1, 0,        //
      0, 0, 0, 1;
  return points;
}

TEST(FitRigid, RecoversQuarterTurnAboutZWithTranslation) {
  const Eigen::Matrix3Xd source = tetrahedron();
  Eigen::Matrix3Xd target(3, 4);
  // (x, y, z) -> (-y, x, z) + (1, 2, 3), written out by hand.
  target << 1, 1, 0, 1,  //
      2, 3, 2, 2,        //
      3, 3, 3, 4;
  const RigidFit fit = fitRigid(source, target);
  ASSERT_FALSE(fit.degenerate);
  Eigen::Matrix3d expected;
  expected << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_TRUE(fit.pose.linear().isApprox(expected, 1e-12)) << fit.pose.linear();
  EXPECT_TRUE(fit.pose.translation().isApprox(Eigen::Vector3d(1, 2, 3), 1e-12));
}

TEST(FitRigid, ReflectedTargetGivesTheBestProperRotation) {
  // Target = source mirrored in z. H = diag(2, 8, -18): without the guard the answer would be the
  // reflection diag(1, 1, -1); with it the least-constrained axis (x, singular value 2) flips
  // too, giving the 180 deg turn about y, diag(-1, 1, -1).
  Eigen::Matrix3Xd source(3, 6);
  source << 1, -1, 0, 0, 0, 0,  //
      0, 0, 2, -2, 0, 0,        //
      0, 0, 0, 0, 3, -3;
  const Eigen::Matrix3Xd target = Eigen::Vector3d(1, 1, -1).asDiagonal() * source;
  const RigidFit fit = fitRigid(source, target);
  EXPECT_FALSE(fit.degenerate);
  EXPECT_NEAR(fit.pose.linear().determinant(), 1.0, 1e-12);
  EXPECT_TRUE(fit.pose.linear().isApprox(Eigen::Vector3d(-1, 1, -1).asDiagonal().toDenseMatrix(), 1e-12))
      << fit.pose.linear();
  EXPECT_LT(fit.pose.translation().norm(), 1e-12);
}

TEST(FitRigid, ZeroAndNegativeWeightsIgnoreAnOutlier) {
  Eigen::Matrix3Xd source(3, 5);
  source.leftCols(4) = tetrahedron();
  source.col(4) = Eigen::Vector3d(5, 5, 5);
  Eigen::Matrix3Xd target = source.colwise() + Eigen::Vector3d(10, -4, 0.5);
  target.col(4) = Eigen::Vector3d(-50, 30, 7);
  Eigen::VectorXd weights(5);
  weights << 1, 2, 1, 0.5, 0;
  RigidFit fit = fitRigid(source, target, weights);
  EXPECT_TRUE(fit.pose.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(fit.pose.translation().isApprox(Eigen::Vector3d(10, -4, 0.5), 1e-12));
  weights(4) = -3.0;  // the reference clamps negative weights to 0
  fit = fitRigid(source, target, weights);
  EXPECT_TRUE(fit.pose.translation().isApprox(Eigen::Vector3d(10, -4, 0.5), 1e-12));
}

TEST(FitRigid, KeepsMillimetresAtUtmOffsets) {
  Eigen::Matrix3Xd source(3, 5);
  source << 0, 30, -20, 5, 12,  //
      0, 4, 25, -30, 8,         //
      0, 1, -1, 2, 6;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.1, 0.2, 1.0).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(619234.5, 5735481.25, 111.0);
  const Eigen::Matrix3Xd target = pose * source;
  const RigidFit fit = fitRigid(source, target);
  EXPECT_LT((fit.pose.translation() - pose.translation()).norm(), 1e-6);
  EXPECT_LT((fit.pose.linear() - pose.linear()).norm(), 1e-10);
}

TEST(FitRigid, CollinearCoincidentAndTooFewPointsAreDegenerate) {
  Eigen::Matrix3Xd line(3, 4);
  line << 0, 1, 2, 3,  //
      0, 2, 4, 6,      //
      0, 3, 6, 9;
  EXPECT_TRUE(fitRigid(line, line).degenerate);
  const Eigen::Matrix3Xd same = Eigen::Vector3d(1, 2, 3).replicate(1, 4);
  EXPECT_TRUE(fitRigid(same, same).degenerate);
  const Eigen::Matrix3Xd two = tetrahedron().leftCols(2);
  EXPECT_TRUE(fitRigid(two, two).degenerate);
  // Planar points pin down the rotation: not degenerate.
  const Eigen::Matrix3Xd triangle = tetrahedron().leftCols(3);
  EXPECT_FALSE(fitRigid(triangle, triangle).degenerate);
}

TEST(FitRigid, RejectsMismatchedSizesAndNonFiniteWeights) {
  const Eigen::Matrix3Xd source = tetrahedron();
  EXPECT_THROW(fitRigid(source, source.leftCols(3)), InputError);
  EXPECT_THROW(fitRigid(source, source, Eigen::Vector3d(1, 1, 1)), InputError);
  EXPECT_THROW(fitRigid(source, source, Eigen::Vector4d(1, NAN, 1, 1)), InputError);
}

TEST(SpansPlane, DistinguishesLinesFromTriangles) {
  Eigen::Matrix3Xd points(3, 3);
  points << 0, 100, 200,  //
      0, 0, 0,            //
      0, 0, 1e-2;
  EXPECT_TRUE(spansPlane(points));
  points(2, 2) = 0.0;
  EXPECT_FALSE(spansPlane(points));
  Eigen::Matrix3Xd weighted(3, 4);
  weighted.leftCols(3) = points;
  weighted.col(3) = Eigen::Vector3d(0, 5, 0);
  EXPECT_TRUE(spansPlane(weighted));
  EXPECT_FALSE(spansPlane(weighted, Eigen::Vector4d(1, 1, 1, 0)));
}

}  // namespace
}  // namespace lightloc::localize
