// Tests of the SCG + odometry Kalman fusion (paper Eq. 3-5).
#include "lightloc/slam/kalman_fusion.h"
#include "lightloc/slam/trajectory_tools.h"
#include "lightloc/train/kmeans.h"
#include "tests/lightloc/slam/loop_trajectory.h"

#include "base/error.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>

namespace lightloc::slam {
namespace {

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

TEST(KalmanFusion, UpdateMatchesTheHandComputedGain) {
  KalmanOptions options;
  options.initial_variance = 1.0;  // P^ = I.
  KalmanFusion filter(Eigen::Isometry3d::Identity(), options);
  // c = 0.5: V = 0.5 I, K = 1 / 1.5 per axis, x = 0 + (2/3) z, P = (1 - 2/3) = 1/3.
  EXPECT_EQ(filter.update(Eigen::Vector3d(3.0, -1.5, 0.75), 0.5), UpdateResult::kApplied);
  EXPECT_NEAR(filter.position().x(), 2.0, 1e-12);
  EXPECT_NEAR(filter.position().y(), -1.0, 1e-12);
  EXPECT_NEAR(filter.position().z(), 0.5, 1e-12);
  EXPECT_TRUE(filter.covariance().isApprox(Eigen::Matrix3d::Identity() / 3.0, 1e-12));
}

TEST(KalmanFusion, PredictRotatesTheIncrementIntoTheWorldAndGrowsTheCovariance) {
  KalmanOptions options;
  options.initial_variance = 0.5;
  options.process_variance_per_metre = 0.1;
  options.process_variance_per_step = 0.01;
  Eigen::Isometry3d start = translation(10.0, 20.0, 1.0);
  start.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  KalmanFusion filter(start, options);
  Eigen::Isometry3d delta = translation(2.0, 0.0, 0.0);  // 2 m forward, then a quarter turn left.
  delta.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  filter.predict(delta);
  EXPECT_TRUE(filter.position().isApprox(Eigen::Vector3d(10.0, 22.0, 1.0), 1e-12));
  EXPECT_TRUE(filter.covariance().isApprox(Eigen::Matrix3d::Identity() * (0.5 + 0.1 * 2.0 + 0.01), 1e-12));
  filter.predict(translation(1.0, 0.0, 0.0));  // Now facing -x.
  EXPECT_TRUE(filter.position().isApprox(Eigen::Vector3d(9.0, 22.0, 1.0), 1e-12));
  EXPECT_TRUE(filter.pose().linear().isApprox(start.linear() * delta.linear(), 1e-12));
}

TEST(KalmanFusion, ConfidenceDecidesHowFarTheEstimateMoves) {
  KalmanOptions options;
  options.initial_variance = 0.01;
  const Eigen::Vector3d z(5.0, 5.0, 0.0);
  KalmanFusion sure(Eigen::Isometry3d::Identity(), options);
  sure.update(z, 1.0);  // V at its floor: the measurement wins.
  EXPECT_LT((sure.position() - z).norm(), 1e-3);
  KalmanFusion unsure(Eigen::Isometry3d::Identity(), options);
  unsure.update(z, 0.0);  // V = I against P^ = 0.01 I: moves 1 % of the way.
  EXPECT_NEAR(unsure.position().x(), 5.0 * 0.01 / 1.01, 1e-12);
  EXPECT_LT(unsure.position().norm(), 0.1);
}

TEST(KalmanFusion, GatesLeaveTheStateUntouched) {
  KalmanOptions options;
  options.min_confidence = 0.3;
  options.max_innovation_m = 20.0;
  KalmanFusion filter(Eigen::Isometry3d::Identity(), options);
  EXPECT_EQ(filter.update(Eigen::Vector3d(1, 0, 0), 0.2), UpdateResult::kLowConfidence);
  EXPECT_EQ(filter.update(Eigen::Vector3d(25, 0, 0), 0.9), UpdateResult::kInnovationTooLarge);
  EXPECT_EQ(filter.position(), Eigen::Vector3d::Zero());
  EXPECT_EQ(filter.covariance(), Eigen::Matrix3d::Identity());
  options = KalmanOptions{};
  options.max_mahalanobis = 3.0;  // P^ + V = 1.1 I: 3.0 sigma is 3.15 m.
  KalmanFusion gated(Eigen::Isometry3d::Identity(), options);
  EXPECT_EQ(gated.update(Eigen::Vector3d(3.3, 0, 0), 0.9), UpdateResult::kInnovationTooLarge);
  EXPECT_EQ(gated.update(Eigen::Vector3d(3.0, 0, 0), 0.9), UpdateResult::kApplied);
}

TEST(KalmanFusion, RejectsBadInput) {
  using ::testing::HasSubstr;
  using ::testing::ThrowsMessage;
  KalmanFusion filter(Eigen::Isometry3d::Identity(), KalmanOptions{});
  EXPECT_THAT([&] { filter.update(Eigen::Vector3d::Zero(), 1.5); },
              ThrowsMessage<InputError>(HasSubstr("confidence 1.5")));
  EXPECT_THAT([&] { filter.update(Eigen::Vector3d(std::nan(""), 0, 0), 0.5); },
              ThrowsMessage<InputError>(HasSubstr("not finite")));
  KalmanOptions bad;
  bad.process_variance_per_metre = -1.0;
  EXPECT_THAT([&] { KalmanFusion(Eigen::Isometry3d::Identity(), bad); },
              ThrowsMessage<InputError>(HasSubstr("process_variance_per_metre")));
  bad = KalmanOptions{};
  bad.min_confidence = 2.0;
  EXPECT_THROW(KalmanFusion(Eigen::Isometry3d::Identity(), bad), InputError);
  const std::vector<Eigen::Isometry3d> odometry(3, Eigen::Isometry3d::Identity());
  EXPECT_THAT([&] { fuseTrajectory(odometry, std::vector<PositionMeasurement>(2)); },
              ThrowsMessage<InputError>(HasSubstr("3 odometry poses but 2 measurements")));
  std::vector<PositionMeasurement> measurements(3);
  measurements[2] = {Eigen::Vector3d::Zero(), -0.1, true};
  EXPECT_THAT([&] { fuseTrajectory(odometry, measurements); }, ThrowsMessage<InputError>(HasSubstr("measurement 2")));
}

TEST(KalmanFusion, WithoutMeasurementsTheFusedTrajectoryIsTheOdometry) {
  const auto truth = test::roundedRectangleLoop(120.0, 60.0, 15.0, 2.0);
  DriftOptions drift;
  drift.yaw_bias_per_metre = 1e-3;
  drift.rotation_noise_per_step = 1e-3;
  const auto odometry = addDrift(truth, drift);
  std::vector<PositionMeasurement> none(odometry.size());
  none[5] = {truth[5].translation(), 0.9, false};  // Present but not valid: must be ignored.
  const auto fused = fuseTrajectory(odometry, none);
  ASSERT_EQ(fused.size(), odometry.size());
  for (std::size_t t = 0; t < fused.size(); ++t) {
    EXPECT_LT((fused[t].translation() - odometry[t].translation()).norm(), 1e-6) << t;
    EXPECT_TRUE(fused[t].linear().isApprox(odometry[t].linear(), 1e-9)) << t;
  }
}

// The paper's experiment in miniature: drifting odometry on a ~1 km loop, corrected by the
// centre of each frame's k-means cluster (what a perfect classifier would predict), with a
// confidence that falls with the distance to the centre, 5 % misclassified frames with low
// confidence and a third of the frames without any classifier output.
TEST(KalmanFusion, ClusterCentresRemoveTheDriftOfAKilometreLoop) {
  const auto truth = test::roundedRectangleLoop(400.0, 150.0, 30.0, 1.0);
  DriftOptions drift;
  drift.yaw_bias_per_metre = 5e-4;
  drift.scale_error = 0.02;
  drift.translation_noise_per_metre = 0.01;
  drift.rotation_noise_per_step = 2e-4;
  drift.seed = 4;
  const auto odometry = addDrift(truth, drift);

  std::vector<Eigen::Vector3d> positions;
  for (const auto& pose : truth) positions.push_back(pose.translation());
  const train::Clustering clusters = train::kmeans(positions, 100);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<PositionMeasurement> measurements(truth.size());
  for (std::size_t t = 0; t < truth.size(); ++t) {
    if (t % 3 == 2) continue;
    const Eigen::Vector3d centre = clusters.centres.row(clusters.labels[t]).transpose();
    const double distance = (centre - positions[t]).norm();
    measurements[t] = {centre, std::clamp(1.0 - distance / 10.0, 0.05, 0.95), true};
    if (unit(rng) < 0.05) {
      const int wrong = static_cast<int>(unit(rng) * 100) % 100;
      measurements[t] = {clusters.centres.row(wrong).transpose(), 0.2 + 0.2 * unit(rng), true};
    }
  }
  FusionOptions options;
  options.kalman.min_confidence = 0.5;
  options.kalman.max_innovation_m = 50.0;
  const auto fused = fuseTrajectory(odometry, measurements, options);

  const double odometry_error = meanPositionError(odometry, truth);
  const double fused_error = meanPositionError(fused, truth);
  std::printf("1 km loop (%.0f m): odometry mean error %.2f m, fused %.2f m\n", pathLength(truth), odometry_error,
              fused_error);
  EXPECT_GT(odometry_error, 20.0);               // The drift is real ...
  EXPECT_LT(fused_error, 0.3 * odometry_error);  // ... and fusion removes most of it.
  EXPECT_LT(fused_error, 5.0);
}

TEST(KalmanFusion, OrientationUpdateSlerpsByTheHandComputedGain) {
  KalmanOptions options;
  options.initial_orientation_variance = 1e-2;
  options.orientation_measurement_variance_scale = 2e-2;
  KalmanFusion filter(Eigen::Isometry3d::Identity(), options);
  // c = 0.5: V_r = 1e-2 = P_r, gain 1/2: half of a 0.4 rad yaw, and P_r halves.
  const Eigen::Quaterniond measured(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  EXPECT_EQ(filter.updateOrientation(measured, 0.5), UpdateResult::kApplied);
  const Eigen::AngleAxisd fused(filter.pose().linear());
  EXPECT_NEAR(fused.angle(), 0.2, 1e-12);
  EXPECT_NEAR(std::abs(fused.axis().z()), 1.0, 1e-12);
  EXPECT_NEAR(filter.orientationVariance(), 5e-3, 1e-15);
  filter.predict(translation(10.0, 0.0, 0.0));  // the variance grows with the distance moved
  EXPECT_NEAR(filter.orientationVariance(), 5e-3 + 10.0 * options.orientation_process_variance_per_metre, 1e-15);
  // The gates and the checks of the position update apply.
  options.max_orientation_innovation_rad = 0.1;
  KalmanFusion gated(Eigen::Isometry3d::Identity(), options);
  EXPECT_EQ(gated.updateOrientation(measured, 0.9), UpdateResult::kInnovationTooLarge);
  EXPECT_TRUE(gated.pose().linear().isApprox(Eigen::Matrix3d::Identity()));
  EXPECT_THROW(gated.updateOrientation(measured, 1.5), InputError);
  EXPECT_THROW(gated.updateOrientation(Eigen::Quaterniond(std::nan(""), 0, 0, 0), 0.5), InputError);
  options.orientation_process_variance_per_metre = -1.0;
  EXPECT_THROW(KalmanFusion(Eigen::Isometry3d::Identity(), options), InputError);
}

// Localized poses (right to centimetres and tenths of a degree) fused with an odometry whose
// heading drifts: position-only fusion keeps turning every predicted step the odometry's wrong
// way, fusing the orientation too keeps the fused pose near the measurements.
TEST(KalmanFusion, LocalizedOrientationsStopTheDriftingHeadingBetweenMeasurements) {
  const auto truth = test::roundedRectangleLoop(400.0, 150.0, 30.0, 4.0);
  DriftOptions drift;
  drift.yaw_bias_per_metre = 2e-3;  // `lightloc fuse --drift 0.002,0.05`
  drift.scale_error = 0.05;
  drift.seed = 5;
  const auto odometry = addDrift(truth, drift);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<PositionMeasurement> with_orientation(truth.size()), position_only(truth.size());
  for (std::size_t t = 0; t < truth.size(); ++t) {
    PositionMeasurement m;
    m.centre = truth[t].translation() + 0.05 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    m.confidence = 0.9;
    m.valid = t % 2 == 0;  // every second frame localized
    m.orientation = Eigen::Quaterniond(truth[t].rotation()) *
                    Eigen::Quaterniond(Eigen::AngleAxisd(0.002 * noise(rng), Eigen::Vector3d::UnitZ()));
    with_orientation[t] = m;
    // Copied after the orientation was set and reset: GCC 12 at -O1 takes the copy of a never
    // engaged std::optional<Quaterniond> for a read of uninitialized memory (-Wmaybe-uninitialized).
    m.orientation.reset();
    position_only[t] = m;
  }
  const double only = meanPositionError(fuseTrajectory(odometry, position_only), truth);
  const double both = meanPositionError(fuseTrajectory(odometry, with_orientation), truth);
  std::printf("drifting heading (%.0f m loop): odometry %.2f m, position-only fusion %.2f m, with orientation %.2f m\n",
              pathLength(truth), meanPositionError(odometry, truth), only, both);
  // Measured: 3.47 m position-only, 0.20 m with orientation (the odometry's 5 % scale error on
  // the frames between measurements is most of what is left).
  EXPECT_LT(both, 0.4);
  EXPECT_LT(both, 0.25 * only);  // far below what the drifting heading leaves
}

}  // namespace
}  // namespace lightloc::slam
