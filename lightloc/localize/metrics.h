// Localization error metrics as the LightLoc reference computes them (test.py, utils/pose_util.py).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <span>
#include <vector>

namespace lightloc::localize {

// Error of one predicted pose against its ground truth.
struct PoseError {
  double position_m = 0.0;       // || t_gt - t_pred ||, 3-D
  double position_xy_m = 0.0;    // the same in x-y only (the reference's planar variant)
  double orientation_deg = 0.0;  // 2 acos(|<q_gt, q_pred>|) in degrees, in [0, 180]
};

// Rotation angle between two orientations, 2 acos(clamp(|<q_a, q_b>|, 0, 1)) in degrees; q and -q
// are the same rotation. The quaternions are normalised first.
double orientationErrorDeg(const Eigen::Quaterniond& ground_truth, const Eigen::Quaterniond& predicted);

// Position and orientation error of `predicted` against `ground_truth` (both LiDAR -> world).
PoseError poseError(const Eigen::Isometry3d& ground_truth, const Eigen::Isometry3d& predicted);

// Thresholds for the "share of frames within" figures; a frame counts when error <= threshold.
struct MetricThresholds {
  std::vector<double> position_m{0.5, 1.0, 2.0};
  std::vector<double> orientation_deg{2.0, 5.0};
  // The joint share: frames within both of these at once (the usual "2 m and 5 deg" success rate).
  double joint_position_m = 2.0;
  double joint_orientation_deg = 5.0;
};

// Throws InputError naming the first threshold that is not a finite positive number.
void validateThresholds(const MetricThresholds& thresholds);

// Fraction of frames whose error is within `threshold`.
struct ShareWithin {
  double threshold = 0.0;
  double fraction = 0.0;
};

// Fraction of frames within both a position and an orientation threshold.
struct JointShareWithin {
  double position_m = 0.0;
  double orientation_deg = 0.0;
  double fraction = 0.0;
};

// Mean / median statistics over the posed frames (NaN, written as JSON null, when there are none);
// the shares within thresholds are over ALL frames, a frame without a pose counting as outside.
struct ErrorStatistics {
  std::size_t frames = 0;    // frames with a pose (the mean and median are over these)
  std::size_t failures = 0;  // frames without a pose (failed or missing); total = frames + failures
  double mean_position_m = 0.0;
  double median_position_m = 0.0;
  double mean_position_xy_m = 0.0;
  double median_position_xy_m = 0.0;
  double mean_orientation_deg = 0.0;
  double median_orientation_deg = 0.0;
  std::vector<ShareWithin> position_within;     // one per MetricThresholds::position_m entry
  std::vector<ShareWithin> orientation_within;  // one per MetricThresholds::orientation_deg entry
  JointShareWithin joint_within;                // within MetricThresholds::joint_position_m and joint_orientation_deg
  std::size_t total() const { return frames + failures; }
};

// Statistics of `errors` and `failures` frames without a pose (shares over both; mean and median
// over `errors`); the median of an even count is the mean of the two middle values (numpy).
ErrorStatistics summarizeErrors(std::span<const PoseError> errors, const MetricThresholds& thresholds,
                                std::size_t failures = 0);

// Median as numpy.median computes it; NaN for an empty input. Takes a copy it may reorder.
double median(std::vector<double> values);

// JSON object of the statistics (see docs/solvers.md for the layout).
nlohmann::json toJson(const ErrorStatistics& statistics);

}  // namespace lightloc::localize
