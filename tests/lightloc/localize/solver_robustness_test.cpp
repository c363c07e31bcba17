// Behaviour both pose solvers share, run through solvePose for each SolverKind.
#include "base/error.h"
#include "lightloc/localize/pose_solver.h"
#include "tests/lightloc/localize/correspondence_fixture.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lightloc::localize {
namespace {

using test::makeCorrespondences;
using test::rotationErrorDeg;
using test::samplePose;

class SolverRobustness : public ::testing::TestWithParam<SolverKind> {
 protected:
  SolverConfig config() const {
    SolverConfig c;
    c.kind = GetParam();
    return c;
  }
};

TEST_P(SolverRobustness, RecoversPoseWithSeventyPercentOutliers) {
  const auto data = makeCorrespondences(1000, 0.7, 0.02, samplePose({12.0, -7.5, 1.5}), 1);
  const PoseEstimate estimate = solvePose(data.source, data.target, config());
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  EXPECT_LT(rotationErrorDeg(estimate.pose, data.pose), 1.0);
  EXPECT_LT((estimate.pose.translation() - data.pose.translation()).norm(), 0.1);
  // Every true inlier is within the threshold; a few outliers may be too.
  EXPECT_GE(estimate.inliers, static_cast<std::size_t>(data.inliers));
  EXPECT_LT(estimate.inliers, static_cast<std::size_t>(data.inliers) + 30);
  EXPECT_EQ(estimate.total, 1000u);
  EXPECT_DOUBLE_EQ(estimate.inlier_ratio, static_cast<double>(estimate.inliers) / 1000.0);
  EXPECT_GT(estimate.hypotheses, 0u);
}

TEST_P(SolverRobustness, RecoversPoseAtUtmSizedWorldOffsets) {
  const auto data = makeCorrespondences(1000, 0.7, 0.02, samplePose({619234.5, 5735481.25, 110.0}), 2);
  const PoseEstimate estimate = solvePose(data.source, data.target, config());
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  EXPECT_LT(rotationErrorDeg(estimate.pose, data.pose), 1.0);
  EXPECT_LT((estimate.pose.translation() - data.pose.translation()).norm(), 0.1);
  EXPECT_GE(estimate.inliers, static_cast<std::size_t>(data.inliers));
}

TEST_P(SolverRobustness, FailsCleanlyWithTwoCorrespondences) {
  const auto data = makeCorrespondences(2, 0.0, 0.0, samplePose({1, 2, 3}), 3);
  const PoseEstimate estimate = solvePose(data.source, data.target, config());
  EXPECT_FALSE(estimate.ok);
  EXPECT_NE(estimate.failure.find("too few"), std::string::npos) << estimate.failure;
  EXPECT_EQ(estimate.total, 2u);
}

TEST_P(SolverRobustness, FailsCleanlyOnCollinearSourcePoints) {
  Eigen::Matrix3Xd source(3, 50);
  for (int i = 0; i < 50; ++i) source.col(i) = Eigen::Vector3d(1.0, 2.0, 0.5) * (i - 25) + Eigen::Vector3d(3, 0, 1);
  const Eigen::Isometry3d pose = samplePose({4, 5, 6});
  const PoseEstimate estimate = solvePose(source, pose * source, config());
  EXPECT_FALSE(estimate.ok);
  EXPECT_NE(estimate.failure.find("degenerate"), std::string::npos) << estimate.failure;
}

TEST_P(SolverRobustness, FailsOrReportsLowSupportOnPureOutliers) {
  const auto data = makeCorrespondences(500, 1.0, 0.0, samplePose({0, 0, 0}), 4);
  const PoseEstimate estimate = solvePose(data.source, data.target, config());
  // A wrong pose collects only a handful of chance inliers, below min_inliers (10).
  EXPECT_FALSE(estimate.ok) << "ok with " << estimate.inliers << " inliers of " << estimate.total;
  EXPECT_NE(estimate.failure.find("inliers"), std::string::npos) << estimate.failure;
  EXPECT_LT(estimate.inlier_ratio, 0.05);
}

TEST_P(SolverRobustness, SameSeedGivesBitIdenticalPose) {
  const auto data = makeCorrespondences(800, 0.6, 0.05, samplePose({3, -2, 1}), 5);
  SolverConfig c = config();
  c.ransac.seed = 42;
  c.sc2pcr.seed = 42;
  c.sc2pcr.subset = CorrespondenceSubset::kRandom;
  c.sc2pcr.max_correspondences = 500;  // exercises the seeded random subset
  const PoseEstimate first = solvePose(data.source, data.target, c);
  const PoseEstimate second = solvePose(data.source, data.target, c);
  ASSERT_TRUE(first.ok) << first.failure;
  EXPECT_TRUE((first.pose.matrix().array() == second.pose.matrix().array()).all());
  EXPECT_EQ(first.inliers, second.inliers);
  EXPECT_EQ(first.hypotheses, second.hypotheses);
}

TEST_P(SolverRobustness, RejectsNonFiniteAndMismatchedInput) {
  auto data = makeCorrespondences(20, 0.0, 0.0, samplePose({0, 0, 0}), 6);
  data.target(1, 7) = std::numeric_limits<double>::quiet_NaN();
  try {
    solvePose(data.source, data.target, config());
    FAIL() << "NaN target accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("target point 7"), std::string::npos) << error.what();
  }
  data.target(1, 7) = 0.0;
  data.source(0, 3) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(solvePose(data.source, data.target, config()), InputError);
  EXPECT_THROW(solvePose(data.source.leftCols(10), data.target, config()), InputError);
}

INSTANTIATE_TEST_SUITE_P(BothSolvers, SolverRobustness, ::testing::Values(SolverKind::kSc2Pcr, SolverKind::kRansac),
                         [](const ::testing::TestParamInfo<SolverKind>& info) { return solverName(info.param); });

TEST(PoseSolver, ParsesSolverNames) {
  EXPECT_EQ(parseSolverKind("sc2pcr"), SolverKind::kSc2Pcr);
  EXPECT_EQ(parseSolverKind("ransac"), SolverKind::kRansac);
  EXPECT_EQ(solverName(parseSolverKind("ransac")), "ransac");
  try {
    parseSolverKind("icp", "--solver");
    FAIL() << "unknown solver accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--solver"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("icp"), std::string::npos);
  }
}

TEST(PoseSolver, DefaultIsSc2Pcr) { EXPECT_EQ(SolverConfig{}.kind, SolverKind::kSc2Pcr); }

}  // namespace
}  // namespace lightloc::localize
