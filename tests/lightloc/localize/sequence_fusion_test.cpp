// The localize-and-fuse pipeline as a library call (issue 16 item 3), on frames already localized
// (no model, no device): the odometry is anchored at frame 0's ground truth, drift is added when
// asked, good measurements pull the fused path back, and the measurement kinds and gates hold.
#include "lightloc/localize/sequence_fusion.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::localize {
namespace {

// `n` frames 2 m apart along a gentle curve, each with a localizer result whose class centre is
// the true position (confidence 0.95) and whose pose is the truth shifted 0.3 m in y.
struct Drive {
  std::vector<TrajectoryFrame> frames;
  std::vector<Eigen::Isometry3d> truth;
};

Drive drive(size_t n) {
  Drive d;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Isometry3d pose = Eigen::Translation3d(1000.0 + 2.0 * double(i), 50.0 + 0.02 * double(i * i), 3.0) *
                             Eigen::AngleAxisd(0.02 * double(i), Eigen::Vector3d::UnitZ());
    d.truth.push_back(pose);
    TrajectoryFrame f;
    f.frame = i;
    f.timestamp = 0.1 * double(i);
    LocalizationResult r;
    r.status = LocalizationStatus::kOk;
    r.class_centre = pose.translation();
    r.confidence = 0.95;
    r.sensor_to_world = Eigen::Translation3d(0.0, 0.3, 0.0) * pose;
    r.map_overlap = 0.8;
    f.localization = r;
    d.frames.push_back(f);
  }
  return d;
}

// The truth seen from an odometry frame of its own: frame 0 at the origin.
std::vector<Eigen::Isometry3d> localOdometry(const std::vector<Eigen::Isometry3d>& truth) {
  std::vector<Eigen::Isometry3d> out;
  for (const auto& p : truth) out.push_back(truth.front().inverse() * p);
  return out;
}

TEST(SequenceFusion, OdometryIsAnchoredAtTheFirstTruePose) {
  const Drive d = drive(20);
  const SequenceFusion r = fuseLocalizedSequence("s", d.frames, d.truth, localOdometry(d.truth), {});
  ASSERT_EQ(r.odometry.size(), 20u);
  EXPECT_LT(r.odometry_mean_error_m, 1e-9);
  EXPECT_EQ(r.measurements_above_gate, 20u);
  EXPECT_EQ(r.fusedFrames().size(), 20u);
  EXPECT_TRUE(r.odometryFrames()[7].sensor_to_world->isApprox(d.truth[7], 1e-9));
}

TEST(SequenceFusion, GoodCentresRemoveMostOfTheDrift) {
  const Drive d = drive(60);
  SequenceFusionOptions options;
  options.drift = slam::DriftOptions{0.01, 0.1};  // 10 mrad/m of heading, 10 % of scale
  const SequenceFusion r = fuseLocalizedSequence("s", d.frames, d.truth, localOdometry(d.truth), options);
  EXPECT_GT(r.odometry_mean_error_m, 3.0) << "the drift must matter";
  EXPECT_LT(r.fused_mean_error_m, 0.2 * r.odometry_mean_error_m);
  for (size_t i = 0; i < r.centre_error.size(); ++i) EXPECT_LT(r.centre_error[i], 1e-9);
  EXPECT_TRUE(std::isnan(r.error_confidence_correlation)) << "constant confidence: no correlation";
}

TEST(SequenceFusion, MeasurementKindsAndFramesWithoutAResult) {
  Drive d = drive(4);
  d.frames[1].localization->status = LocalizationStatus::kSolverFailed;
  d.frames[2].localization.reset();  // the localizer did not run on it
  d.frames[3].localization->status = LocalizationStatus::kUnreadable;
  EXPECT_FALSE(fusionMeasurement(d.frames[3], FusionMeasurementKind::kCentre).valid) << "an unreadable scan";
  const auto centre = [&](size_t i) { return fusionMeasurement(d.frames[i], FusionMeasurementKind::kCentre); };
  const auto pose = [&](size_t i) { return fusionMeasurement(d.frames[i], FusionMeasurementKind::kPose); };
  EXPECT_TRUE(centre(1).valid) << "the class centre exists without a pose";
  EXPECT_FALSE(pose(1).valid);
  EXPECT_FALSE(centre(2).valid);
  EXPECT_FALSE(pose(2).valid);
  EXPECT_DOUBLE_EQ(pose(0).confidence, 0.8);  // the map overlap when there is one
  EXPECT_NEAR((pose(0).centre - d.truth[0].translation()).norm(), 0.3, 1e-9);
  ASSERT_TRUE(pose(0).orientation.has_value());  // a pose carries its orientation, a centre none
  EXPECT_TRUE(pose(0).orientation->isApprox(Eigen::Quaterniond(d.truth[0].rotation()), 1e-12));
  EXPECT_FALSE(centre(0).orientation.has_value());
  d.frames[0].localization->refined = true;
  d.frames[0].localization->refine_fitness = 0.93;
  EXPECT_DOUBLE_EQ(pose(0).confidence, 0.93);  // the refinement's fitness where it ran
}

TEST(SequenceFusion, LocalizedOrientationsCorrectADriftingHeading) {
  const Drive d = drive(60);
  SequenceFusionOptions options;
  options.measurements = FusionMeasurementKind::kPose;
  options.drift = slam::DriftOptions{0.01, 0.0};  // 10 mrad/m of heading
  const SequenceFusion both = fuseLocalizedSequence("s", d.frames, d.truth, localOdometry(d.truth), options);
  options.fuse_orientation = false;
  const SequenceFusion position_only = fuseLocalizedSequence("s", d.frames, d.truth, localOdometry(d.truth), options);
  EXPECT_FALSE(position_only.measurements[5].orientation.has_value());
  // The poses are 0.3 m off in y: fusing their orientations keeps the fused track near that, the
  // position-only filter lags behind a heading that turns 20 mrad per step.
  EXPECT_LT(both.fused_mean_error_m, 0.5);
  EXPECT_LT(both.fused_mean_error_m, position_only.fused_mean_error_m);
}

TEST(SequenceFusion, RefusesOdometryOfAnotherLength) {
  const Drive d = drive(5);
  std::vector<Eigen::Isometry3d> short_odometry = localOdometry(d.truth);
  short_odometry.pop_back();
  try {
    fuseLocalizedSequence("seq07", d.frames, d.truth, short_odometry, {});
    FAIL() << "accepted 4 odometry poses for 5 frames";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("seq07: 4 odometry poses"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::localize
