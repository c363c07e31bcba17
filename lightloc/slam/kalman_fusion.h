// Kalman fusion of LiDAR odometry with SCG cluster-centre measurements (paper Sec. 3.2, Eq. 3-5):
// the odometry predicts the position, the classifier's predicted cluster centre corrects it with a
// measurement variance that shrinks as the classifier's confidence grows.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>
#include <optional>
#include <vector>

namespace lightloc::slam {

struct KalmanOptions {
  double initial_variance = 1.0;             // P_0 per axis [m^2] around the initial position.
  double process_variance_per_metre = 0.05;  // W_t per axis [m^2] added per metre of odometry motion.
  double process_variance_per_step = 0.0;    // W_t per axis [m^2] added at every prediction.
  // V_t = I * max(measurement_variance_scale * (1 - c), min_measurement_variance); the paper
  // uses scale 1. The floor keeps the gain finite when c = 1 and P^ = 0.
  double measurement_variance_scale = 1.0;
  double min_measurement_variance = 1e-6;
  double min_confidence = 0.0;  // Measurements with c below this are ignored.
  // Gates on the innovation z - x^: a Euclidean distance [m] and a Mahalanobis distance
  // (sqrt of e^T (P^ + V)^-1 e); an implausibly far centre is a misclassification.
  double max_innovation_m = std::numeric_limits<double>::infinity();
  double max_mahalanobis = std::numeric_limits<double>::infinity();
  // Orientation, fused only from measurements that carry one (localized poses, not cluster
  // centres): the same filter on the rotation error, isotropic, one variance [rad^2]. Without
  // it a drifting odometry heading turns every predicted step the wrong way between measurements.
  double initial_orientation_variance = 1e-2;
  double orientation_process_variance_per_metre = 1e-5;
  double orientation_measurement_variance_scale = 1e-3;  // V_r = scale * (1 - c), floored as V_t
  double max_orientation_innovation_rad = std::numeric_limits<double>::infinity();
};

// Why update() did or did not apply a measurement.
enum class UpdateResult { kApplied, kLowConfidence, kInnovationTooLarge };

// Position-only Kalman filter (state x in R^3, covariance P) whose orientation follows the odometry.
class KalmanFusion {
 public:
  // Starts at `initial_pose` with covariance initial_variance * I; throws InputError on bad options.
  KalmanFusion(const Eigen::Isometry3d& initial_pose, const KalmanOptions& options);

  // Eq. 3 with F_t = I: moves the state by odom_delta's translation expressed in the world frame
  // (through the current orientation), composes the orientation, and adds the process noise.
  // odom_delta is the relative odometry motion T_{t-1}^{-1} T_t.
  void predict(const Eigen::Isometry3d& odom_delta);

  // Eq. 4-5: fuses a cluster-centre measurement z with confidence c in [0, 1]
  // (InputError outside it or for non-finite z); returns whether the gates let it through.
  UpdateResult update(const Eigen::Vector3d& z, double confidence);
  // Fuses a measured orientation with confidence c: slerp towards it by the gain
  // P_r / (P_r + V_r); InputError for c outside [0, 1] or a non-finite quaternion.
  UpdateResult updateOrientation(const Eigen::Quaterniond& measured, double confidence);

  // The fused pose: filtered position, odometry-propagated orientation.
  Eigen::Isometry3d pose() const;
  // Current position estimate x and its covariance P.
  const Eigen::Vector3d& position() const { return position_; }
  const Eigen::Matrix3d& covariance() const { return covariance_; }
  // Variance of the orientation estimate [rad^2].
  double orientationVariance() const { return orientation_variance_; }

 private:
  KalmanOptions options_;
  Eigen::Vector3d position_;
  Eigen::Quaterniond orientation_;  // Renormalised after every step so that long runs stay rotations.
  Eigen::Matrix3d covariance_;
  double orientation_variance_ = 0.0;
};

// One classifier output per frame: the predicted cluster centre and its confidence; frames
// without a classifier output have valid = false.
struct PositionMeasurement {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double confidence = 0.0;
  bool valid = false;
  // A localized pose's orientation (sensor to world), fused after an applied position update.
  std::optional<Eigen::Quaterniond> orientation;
};

struct FusionOptions {
  KalmanOptions kalman;
  // Pose of odometry frame 0 in the world; when absent the odometry is taken to be in world
  // coordinates already (as for artificially drifted ground truth).
  std::optional<Eigen::Isometry3d> initial_pose;
};

// Runs the filter over a whole sequence: predict with each odometry increment, then update with
// that frame's measurement if valid (and its orientation, if it has one and the position passed). Returns one fused
// pose per odometry pose; throws InputError when the sizes differ.
std::vector<Eigen::Isometry3d> fuseTrajectory(const std::vector<Eigen::Isometry3d>& odometry,
                                              const std::vector<PositionMeasurement>& measurements,
                                              const FusionOptions& options = {});

}  // namespace lightloc::slam
