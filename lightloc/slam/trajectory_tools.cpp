// Artificial drift and trajectory error helpers.
#include "lightloc/slam/trajectory_tools.h"

#include "base/error.h"

#include <cmath>
#include <random>
#include <string>

namespace lightloc::slam {

std::vector<Eigen::Isometry3d> addDrift(const std::vector<Eigen::Isometry3d>& ground_truth,
                                        const DriftOptions& options) {
  for (double v : {options.yaw_bias_per_metre, options.scale_error, options.translation_noise_per_metre,
                   options.rotation_noise_per_step}) {
    if (!std::isfinite(v)) throw InputError("addDrift: DriftOptions fields must be finite");
  }
  if (options.translation_noise_per_metre < 0.0 || options.rotation_noise_per_step < 0.0) {
    throw InputError("addDrift: DriftOptions noise standard deviations must be >= 0");
  }
  std::vector<Eigen::Isometry3d> odometry;
  if (ground_truth.empty()) return odometry;
  for (std::size_t t = 0; t < ground_truth.size(); ++t) {
    if (!ground_truth[t].matrix().allFinite()) {
      throw InputError("addDrift: ground-truth pose " + std::to_string(t) + " is not finite");
    }
  }
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  odometry.reserve(ground_truth.size());
  odometry.push_back(ground_truth.front());
  for (std::size_t t = 1; t < ground_truth.size(); ++t) {
    const Eigen::Isometry3d delta = ground_truth[t - 1].inverse() * ground_truth[t];
    const double step = delta.translation().norm();
    const Eigen::Vector3d noise_t(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d noise_r(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d rotation_vector =
        Eigen::Vector3d(0, 0, options.yaw_bias_per_metre * step) + options.rotation_noise_per_step * noise_r;
    Eigen::Isometry3d drifted = Eigen::Isometry3d::Identity();
    const double angle = rotation_vector.norm();
    if (angle > 0.0) drifted.linear() = Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix();
    drifted.linear() = drifted.linear() * delta.linear();
    drifted.translation() =
        (1.0 + options.scale_error) * delta.translation() + options.translation_noise_per_metre * step * noise_t;
    odometry.push_back(odometry.back() * drifted);
  }
  return odometry;
}

double pathLength(const std::vector<Eigen::Isometry3d>& poses) {
  double length = 0.0;
  for (std::size_t t = 1; t < poses.size(); ++t) length += (poses[t].translation() - poses[t - 1].translation()).norm();
  return length;
}

std::vector<double> positionErrors(const std::vector<Eigen::Isometry3d>& estimate,
                                   const std::vector<Eigen::Isometry3d>& reference) {
  if (estimate.size() != reference.size()) {
    throw InputError("positionErrors: estimate has " + std::to_string(estimate.size()) + " poses, reference " +
                     std::to_string(reference.size()));
  }
  std::vector<double> errors(estimate.size());
  for (std::size_t t = 0; t < estimate.size(); ++t) {
    errors[t] = (estimate[t].translation() - reference[t].translation()).norm();
  }
  return errors;
}

double meanPositionError(const std::vector<Eigen::Isometry3d>& estimate,
                         const std::vector<Eigen::Isometry3d>& reference) {
  const std::vector<double> errors = positionErrors(estimate, reference);
  if (errors.empty()) return 0.0;
  double sum = 0.0;
  for (double e : errors) sum += e;
  return sum / static_cast<double>(errors.size());
}

}  // namespace lightloc::slam
