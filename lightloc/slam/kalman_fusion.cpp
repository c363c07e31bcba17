// Kalman fusion of odometry and SCG measurements (paper Eq. 3-5).
#include "lightloc/slam/kalman_fusion.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lightloc::slam {
namespace {

void requireNonNegative(double value, const char* field) {
  if (!(value >= 0.0) || std::isnan(value)) {
    throw InputError(std::string("KalmanOptions.") + field + " must be >= 0 (got " + std::to_string(value) + ")");
  }
}

void validate(const KalmanOptions& o) {
  requireNonNegative(o.initial_variance, "initial_variance");
  requireNonNegative(o.process_variance_per_metre, "process_variance_per_metre");
  requireNonNegative(o.process_variance_per_step, "process_variance_per_step");
  requireNonNegative(o.measurement_variance_scale, "measurement_variance_scale");
  requireNonNegative(o.max_innovation_m, "max_innovation_m");
  requireNonNegative(o.max_mahalanobis, "max_mahalanobis");
  requireNonNegative(o.initial_orientation_variance, "initial_orientation_variance");
  requireNonNegative(o.orientation_process_variance_per_metre, "orientation_process_variance_per_metre");
  requireNonNegative(o.orientation_measurement_variance_scale, "orientation_measurement_variance_scale");
  requireNonNegative(o.max_orientation_innovation_rad, "max_orientation_innovation_rad");
  if (!(o.min_measurement_variance > 0.0) || !std::isfinite(o.min_measurement_variance)) {
    throw InputError("KalmanOptions.min_measurement_variance must be finite and > 0");
  }
  if (!(o.min_confidence >= 0.0 && o.min_confidence <= 1.0)) {
    throw InputError("KalmanOptions.min_confidence must lie in [0, 1]");
  }
  if (!std::isfinite(o.initial_variance) || !std::isfinite(o.process_variance_per_metre) ||
      !std::isfinite(o.process_variance_per_step) || !std::isfinite(o.measurement_variance_scale) ||
      !std::isfinite(o.initial_orientation_variance) || !std::isfinite(o.orientation_process_variance_per_metre) ||
      !std::isfinite(o.orientation_measurement_variance_scale)) {
    throw InputError("KalmanOptions: variances must be finite");
  }
}

void requireFinitePose(const Eigen::Isometry3d& pose, const std::string& what) {
  if (!pose.matrix().allFinite()) throw InputError(what + " is not finite");
}

}  // namespace

KalmanFusion::KalmanFusion(const Eigen::Isometry3d& initial_pose, const KalmanOptions& options)
    : options_(options),
      position_(initial_pose.translation()),
      orientation_(initial_pose.rotation()),
      covariance_(Eigen::Matrix3d::Identity() * options.initial_variance),
      orientation_variance_(options.initial_orientation_variance) {
  validate(options_);
  requireFinitePose(initial_pose, "KalmanFusion: initial pose");
  orientation_.normalize();
}

void KalmanFusion::predict(const Eigen::Isometry3d& odom_delta) {
  requireFinitePose(odom_delta, "KalmanFusion::predict: odometry increment");
  const double distance = odom_delta.translation().norm();
  position_ += orientation_ * odom_delta.translation();
  orientation_ = (orientation_ * Eigen::Quaterniond(odom_delta.rotation())).normalized();
  covariance_ += Eigen::Matrix3d::Identity() *
                 (options_.process_variance_per_metre * distance + options_.process_variance_per_step);
  orientation_variance_ += options_.orientation_process_variance_per_metre * distance;
}

UpdateResult KalmanFusion::update(const Eigen::Vector3d& z, double confidence) {
  if (!(confidence >= 0.0 && confidence <= 1.0)) {
    throw InputError("KalmanFusion::update: confidence " + std::to_string(confidence) + " outside [0, 1]");
  }
  if (!z.allFinite()) throw InputError("KalmanFusion::update: measured cluster centre is not finite");
  if (confidence < options_.min_confidence) return UpdateResult::kLowConfidence;

  const double v =
      std::max(options_.measurement_variance_scale * (1.0 - confidence), options_.min_measurement_variance);
  const Eigen::Matrix3d innovation_cov = covariance_ + Eigen::Matrix3d::Identity() * v;
  const Eigen::Vector3d innovation = z - position_;
  if (innovation.norm() > options_.max_innovation_m) return UpdateResult::kInnovationTooLarge;
  const auto solver = innovation_cov.ldlt();
  if (std::isfinite(options_.max_mahalanobis) &&
      std::sqrt(innovation.dot(solver.solve(innovation))) > options_.max_mahalanobis) {
    return UpdateResult::kInnovationTooLarge;
  }
  // K = P^ (V + P^)^-1; both are symmetric, so K^T = (V + P^)^-1 P^ is one solve.
  const Eigen::Matrix3d gain = solver.solve(covariance_).transpose();
  position_ += gain * innovation;
  covariance_ = (Eigen::Matrix3d::Identity() - gain) * covariance_;
  covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();  // Keep it symmetric against round-off.
  return UpdateResult::kApplied;
}

UpdateResult KalmanFusion::updateOrientation(const Eigen::Quaterniond& measured, double confidence) {
  if (!(confidence >= 0.0 && confidence <= 1.0)) {
    throw InputError("KalmanFusion::updateOrientation: confidence " + std::to_string(confidence) + " outside [0, 1]");
  }
  if (!measured.coeffs().allFinite() || measured.norm() < 0.5) {
    throw InputError("KalmanFusion::updateOrientation: measured orientation is not a finite rotation");
  }
  if (confidence < options_.min_confidence) return UpdateResult::kLowConfidence;
  const Eigen::Quaterniond q = measured.normalized();
  if (orientation_.angularDistance(q) > options_.max_orientation_innovation_rad) {
    return UpdateResult::kInnovationTooLarge;
  }
  const double v =
      std::max(options_.orientation_measurement_variance_scale * (1.0 - confidence), options_.min_measurement_variance);
  const double gain = orientation_variance_ / (orientation_variance_ + v);
  orientation_ = orientation_.slerp(gain, q).normalized();
  orientation_variance_ *= 1.0 - gain;
  return UpdateResult::kApplied;
}

Eigen::Isometry3d KalmanFusion::pose() const {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = orientation_.toRotationMatrix();
  pose.translation() = position_;
  return pose;
}

std::vector<Eigen::Isometry3d> fuseTrajectory(const std::vector<Eigen::Isometry3d>& odometry,
                                              const std::vector<PositionMeasurement>& measurements,
                                              const FusionOptions& options) {
  if (odometry.size() != measurements.size()) {
    throw InputError("fuseTrajectory: " + std::to_string(odometry.size()) + " odometry poses but " +
                     std::to_string(measurements.size()) + " measurements");
  }
  std::vector<Eigen::Isometry3d> fused;
  if (odometry.empty()) return fused;
  fused.reserve(odometry.size());
  KalmanFusion filter(options.initial_pose.value_or(odometry.front()), options.kalman);
  for (std::size_t t = 0; t < odometry.size(); ++t) {
    requireFinitePose(odometry[t], "fuseTrajectory: odometry pose " + std::to_string(t));
    if (t > 0) filter.predict(odometry[t - 1].inverse() * odometry[t]);
    const PositionMeasurement& m = measurements[t];
    if (m.valid) {
      try {
        if (filter.update(m.centre, m.confidence) == UpdateResult::kApplied && m.orientation) {
          filter.updateOrientation(*m.orientation, m.confidence);
        }
      } catch (const InputError& e) {
        throw InputError("fuseTrajectory: measurement " + std::to_string(t) + ": " + e.what());
      }
    }
    fused.push_back(filter.pose());
  }
  return fused;
}

}  // namespace lightloc::slam
