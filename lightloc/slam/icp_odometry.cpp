// KISS-ICP style odometry: crop, double voxel downsampling, constant-velocity prediction,
// adaptive-threshold robust ICP, map update.
#include "lightloc/slam/icp_odometry.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lightloc::slam {
namespace {

void requirePositive(double value, const char* field) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw InputError(std::string("IcpConfig.") + field + " must be finite and > 0 (got " + std::to_string(value) + ")");
  }
}

const IcpConfig& validated(const IcpConfig& c) {
  requirePositive(c.max_range, "max_range");
  requirePositive(c.voxel_size, "voxel_size");
  requirePositive(c.initial_threshold, "initial_threshold");
  if (!(c.min_range >= 0.0 && c.min_range < c.max_range)) {
    throw InputError("IcpConfig.min_range must lie in [0, max_range)");
  }
  if (!(c.min_motion >= 0.0) || !std::isfinite(c.min_motion)) throw InputError("IcpConfig.min_motion must be >= 0");
  if (!(c.initial_search_m >= 0.0) || !std::isfinite(c.initial_search_m)) {
    throw InputError("IcpConfig.initial_search_m must be finite and >= 0");
  }
  if (c.initial_search_m > 0.0) requirePositive(c.initial_search_step_m, "initial_search_step_m");
  if (c.initial_search_m > 0.0 && c.initial_search_m / c.initial_search_step_m > 100.0) {
    throw InputError("IcpConfig.initial_search_m / initial_search_step_m must be at most 100");
  }
  if (c.max_points_per_voxel < 1) throw InputError("IcpConfig.max_points_per_voxel must be >= 1");
  if (c.solver.max_iterations < 1) throw InputError("IcpConfig.solver.max_iterations must be >= 1");
  if (c.solver.num_threads < 1) throw InputError("IcpConfig.solver.num_threads must be >= 1");
  if (!(c.solver.convergence_criterion > 0.0)) throw InputError("IcpConfig.solver.convergence_criterion must be > 0");
  return c;
}

// Projects the rotation back onto SO(3). Needed because the velocity poses[n-2]^-1 * poses[n-1]
// inverts by transposing: any non-orthogonality roughly doubles every frame through the
// prediction and wrecks tracking after a few dozen frames.
Eigen::Isometry3d orthonormalized(const Eigen::Isometry3d& pose) {
  Eigen::Isometry3d result = pose;
  result.linear() = Eigen::Quaterniond(pose.linear()).normalized().toRotationMatrix();
  return result;
}

}  // namespace

AdaptiveThreshold::AdaptiveThreshold(double initial_threshold, double min_motion, double max_range)
    : initial_threshold_(initial_threshold), min_motion_(min_motion), max_range_(max_range) {}

double AdaptiveThreshold::sigma() const {
  return samples_ == 0 ? initial_threshold_ : std::sqrt(sum_squared_error_ / samples_);
}

void AdaptiveThreshold::update(const Eigen::Isometry3d& model_deviation) {
  const double cos_theta = std::clamp(0.5 * (model_deviation.linear().trace() - 1.0), -1.0, 1.0);
  const double theta = std::acos(cos_theta);
  const double error = model_deviation.translation().norm() + 2.0 * max_range_ * std::sin(0.5 * theta);
  // Standing still would shrink sigma towards 0 and starve the next real motion of correspondences.
  if (error > min_motion_) {
    sum_squared_error_ += error * error;
    ++samples_;
  }
}

IcpOdometry::IcpOdometry(const IcpConfig& config)
    : config_(validated(config)),
      map_(config.voxel_size, config.max_points_per_voxel),
      threshold_(config.initial_threshold, config.min_motion, config.max_range) {}

Eigen::Isometry3d IcpOdometry::registerFrame(const std::vector<Eigen::Vector3f>& points_in_sensor_frame) {
  const double max_r2 = config_.max_range * config_.max_range;
  const double min_r2 = config_.min_range * config_.min_range;
  std::vector<Eigen::Vector3d> cropped;
  cropped.reserve(points_in_sensor_frame.size());
  for (const auto& p : points_in_sensor_frame) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = p.cast<double>();
    const double r2 = q.squaredNorm();
    if (r2 <= max_r2 && r2 >= min_r2) cropped.push_back(q);
  }
  if (cropped.empty()) {
    throw InputError("IcpOdometry::registerFrame: frame " + std::to_string(poses_.size()) +
                     " has no finite point within [min_range, max_range]");
  }
  // The finer cloud feeds the map, the coarser one (fewer, well spread points) the registration.
  const std::vector<Eigen::Vector3d> map_points = voxelDownsample(cropped, 0.5 * config_.voxel_size);
  const std::vector<Eigen::Vector3d> source = voxelDownsample(map_points, 1.5 * config_.voxel_size);

  const std::size_t n = poses_.size();
  const Eigen::Isometry3d last = n > 0 ? poses_[n - 1] : Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d velocity = n > 1 ? poses_[n - 2].inverse() * poses_[n - 1] : Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d prediction = last * velocity;

  const double sigma = threshold_.sigma();
  Eigen::Isometry3d guess = prediction;
  const Eigen::Isometry3d pose =
      n == 1 && config_.initial_search_m > 0.0
          ? orthonormalized(registerSecondFrame(source, last, sigma, guess))
          : orthonormalized(alignPointsToMap(source, map_, prediction, 3.0 * sigma, sigma / 3.0, config_.solver));
  // The searched start counts as the prediction: its offset is not a model error.
  threshold_.update(guess.inverse() * pose);

  std::vector<Eigen::Vector3d> world(map_points.size());
  for (std::size_t i = 0; i < map_points.size(); ++i) world[i] = pose * map_points[i];
  map_.addPoints(world);
  map_.removeFar(pose.translation(), config_.max_range);
  poses_.push_back(pose);
  return pose;
}

Eigen::Isometry3d IcpOdometry::registerSecondFrame(const std::vector<Eigen::Vector3d>& source,
                                                   const Eigen::Isometry3d& last, double sigma,
                                                   Eigen::Isometry3d& guess) const {
  // Scored by the share of the scan within half a map voxel of the map after registration; the
  // offsets are tried nearest first and a farther one must score strictly higher, so a sensor
  // that starts at rest keeps the zero offset.
  const double inlier_sq = 0.25 * config_.voxel_size * config_.voxel_size;
  auto score = [&](const Eigen::Isometry3d& pose) {
    std::size_t near = 0;
    for (const Eigen::Vector3d& p : source) near += map_.nearest(pose * p).second <= inlier_sq ? 1 : 0;
    return double(near) / double(std::max<std::size_t>(source.size(), 1));
  };
  std::vector<Eigen::Vector3d> offsets{Eigen::Vector3d::Zero()};
  const int steps = static_cast<int>(std::floor(config_.initial_search_m / config_.initial_search_step_m + 1e-9));
  for (int k = 1; k <= steps; ++k) {
    const double d = k * config_.initial_search_step_m;
    for (const Eigen::Vector3d& axis : {Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Vector3d(0.0, 1.0, 0.0)}) {
      offsets.push_back(d * axis);
      offsets.push_back(-d * axis);
    }
  }
  Eigen::Isometry3d best = last;
  double best_score = -1.0;
  for (const Eigen::Vector3d& offset : offsets) {
    const Eigen::Isometry3d start = last * Eigen::Translation3d(offset);
    const Eigen::Isometry3d pose = alignPointsToMap(source, map_, start, 3.0 * sigma, sigma / 3.0, config_.solver);
    const double s = score(pose);
    if (s > best_score) {
      best_score = s;
      best = pose;
      guess = start;
    }
  }
  return best;
}

}  // namespace lightloc::slam
