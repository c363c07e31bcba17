// Metric formulas against hand-computed cases.
#include "lightloc/localize/metrics.h"
#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace lightloc::localize {
namespace {

Eigen::Isometry3d rotationAbout(const Eigen::Vector3d& axis, double degrees) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
  return pose;
}

TEST(OrientationError, QuarterTurnIsNinetyDegrees) {
  EXPECT_NEAR(poseError(Eigen::Isometry3d::Identity(), rotationAbout({1, 0, 0}, 90)).orientation_deg, 90.0, 1e-9);
  EXPECT_NEAR(poseError(rotationAbout({0, 0, 1}, 10), rotationAbout({0, 0, 1}, -25)).orientation_deg, 35.0, 1e-9);
  EXPECT_NEAR(poseError(Eigen::Isometry3d::Identity(), rotationAbout({0, 1, 1}, 180)).orientation_deg, 180.0, 1e-6);
}

TEST(OrientationError, OppositeQuaternionsAreTheSameRotation) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond minus_q(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_EQ(orientationErrorDeg(q, minus_q), 0.0);
  EXPECT_EQ(orientationErrorDeg(q, q), 0.0);  // |<q, q>| may round above 1: clamped, not NaN
  // Unnormalised input is normalised first: 2 * (1, 0, 0, 0) is still the identity.
  EXPECT_NEAR(orientationErrorDeg(Eigen::Quaterniond(2, 0, 0, 0),
                                  Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()))),
              0.1 * 180.0 / std::numbers::pi, 1e-9);
}

TEST(PositionError, IsEuclideanIn3dAndInXy) {
  Eigen::Isometry3d ground_truth = Eigen::Isometry3d::Identity(), predicted = Eigen::Isometry3d::Identity();
  ground_truth.translation() = Eigen::Vector3d(619000.0, 5735000.0, 100.0);
  predicted.translation() = ground_truth.translation() + Eigen::Vector3d(3.0, -4.0, 12.0);
  const PoseError error = poseError(ground_truth, predicted);
  EXPECT_DOUBLE_EQ(error.position_m, 13.0);
  EXPECT_DOUBLE_EQ(error.position_xy_m, 5.0);
  EXPECT_EQ(error.orientation_deg, 0.0);
}

TEST(Median, MatchesNumpyForOddEvenAndEmpty) {
  EXPECT_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_TRUE(std::isnan(median({})));
}

TEST(SummarizeErrors, MeansMediansAndSharesWithin) {
  const std::vector<PoseError> errors{{0.4, 0.3, 1.0}, {1.0, 0.8, 2.0}, {1.9, 1.5, 4.0}, {6.7, 6.0, 9.0}};
  const ErrorStatistics statistics = summarizeErrors(errors, MetricThresholds{});
  EXPECT_EQ(statistics.frames, 4u);
  EXPECT_DOUBLE_EQ(statistics.mean_position_m, 2.5);
  EXPECT_DOUBLE_EQ(statistics.median_position_m, 1.45);
  EXPECT_DOUBLE_EQ(statistics.mean_position_xy_m, 2.15);
  EXPECT_DOUBLE_EQ(statistics.median_position_xy_m, 1.15);
  EXPECT_DOUBLE_EQ(statistics.mean_orientation_deg, 4.0);
  EXPECT_DOUBLE_EQ(statistics.median_orientation_deg, 3.0);
  ASSERT_EQ(statistics.position_within.size(), 3u);
  EXPECT_EQ(statistics.position_within[0].threshold, 0.5);
  EXPECT_EQ(statistics.position_within[0].fraction, 0.25);
  EXPECT_EQ(statistics.position_within[1].fraction, 0.5);  // 1.0 <= 1.0 counts
  EXPECT_EQ(statistics.position_within[2].fraction, 0.75);
  ASSERT_EQ(statistics.orientation_within.size(), 2u);
  EXPECT_EQ(statistics.orientation_within[0].fraction, 0.5);
  EXPECT_EQ(statistics.orientation_within[1].fraction, 0.75);
}

// Frames without a pose are failures: outside every share, beside the mean and median.
TEST(SummarizeErrors, FailuresCountAgainstEverySharePassedOverByTheMeans) {
  const std::vector<PoseError> errors{{0.4, 0.3, 1.0}, {1.0, 0.8, 6.0}, {1.9, 1.5, 4.0}, {6.7, 6.0, 9.0}};
  const ErrorStatistics s = summarizeErrors(errors, MetricThresholds{}, 4);
  EXPECT_EQ(s.frames, 4u);
  EXPECT_EQ(s.failures, 4u);
  EXPECT_EQ(s.total(), 8u);
  EXPECT_DOUBLE_EQ(s.mean_position_m, 2.5);  // over the posed frames only
  EXPECT_EQ(s.position_within[2].fraction, 3.0 / 8.0);
  EXPECT_EQ(s.orientation_within[1].fraction, 2.0 / 8.0);
  // Joint: within 2 m AND 5 deg (frame 1 is 1.0 m but 6 deg, so only frames 0 and 2).
  EXPECT_EQ(s.joint_within.position_m, 2.0);
  EXPECT_EQ(s.joint_within.orientation_deg, 5.0);
  EXPECT_EQ(s.joint_within.fraction, 2.0 / 8.0);
  const nlohmann::json json = toJson(s);
  EXPECT_EQ(json.at("frames"), 8);
  EXPECT_EQ(json.at("posed"), 4);
  EXPECT_EQ(json.at("failures"), 4);
  EXPECT_DOUBLE_EQ(json.at("within_joint").at("fraction").get<double>(), 0.25);
  // Every frame failed: the shares are zero, not undefined; the means have nothing to cover.
  const ErrorStatistics none = summarizeErrors({}, MetricThresholds{}, 3);
  EXPECT_EQ(none.position_within[0].fraction, 0.0);
  EXPECT_EQ(none.joint_within.fraction, 0.0);
  EXPECT_TRUE(std::isnan(none.mean_position_m));
}

TEST(SummarizeErrors, UsesTheGivenThresholdList) {
  const std::vector<PoseError> errors{{0.1, 0.1, 0.1}, {0.3, 0.3, 0.3}};
  const ErrorStatistics statistics = summarizeErrors(errors, MetricThresholds{{0.2}, {0.05, 0.2, 1.0}});
  ASSERT_EQ(statistics.position_within.size(), 1u);
  EXPECT_EQ(statistics.position_within[0].fraction, 0.5);
  ASSERT_EQ(statistics.orientation_within.size(), 3u);
  EXPECT_EQ(statistics.orientation_within[2].fraction, 1.0);
}

TEST(SummarizeErrors, RejectsBadThresholds) {
  try {
    summarizeErrors({}, MetricThresholds{{0.5, -1.0}, {2.0}});
    FAIL() << "negative threshold accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("position_m[1]"), std::string::npos) << error.what();
  }
  EXPECT_THROW(validateThresholds(MetricThresholds{{1.0}, {NAN}}), InputError);
}

TEST(SummarizeErrors, EmptyInputSerialisesAsNull) {
  const nlohmann::json json = toJson(summarizeErrors({}, MetricThresholds{}));
  EXPECT_EQ(json.at("frames"), 0);
  EXPECT_TRUE(nlohmann::json::parse(json.dump()).at("position_m").at("mean").is_null());
}

}  // namespace
}  // namespace lightloc::localize
