// ICP against the scene map (see the header).
#include "lightloc/localize/pose_refinement.h"

#include "base/error.h"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <unordered_set>

namespace lightloc::localize {

namespace {

constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
constexpr double kCellRange = double(int64_t{1} << 20);

// Grid cell of p (false when out of the 21-bit range per axis).
bool cellOf(const Eigen::Vector3d& p, double cell, int64_t c[3]) {
  for (int k = 0; k < 3; ++k) {
    const double v = std::floor(p[k] / cell);
    if (!std::isfinite(v) || std::abs(v) >= kCellRange - 2) return false;
    c[k] = static_cast<int64_t>(v);
  }
  return true;
}

uint64_t key(int64_t x, int64_t y, int64_t z) {
  return (uint64_t(x) & kMask) | ((uint64_t(y) & kMask) << 21) | ((uint64_t(z) & kMask) << 42);
}

}  // namespace

template <class Visit>
void PoseRefiner::forEachInNeighbourCells(const int64_t c[3], Visit&& visit) const {
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
        if (it == cells_.end()) continue;
        for (const uint32_t i : it->second) visit(i);
      }
}

void validateRefineOptions(const RefineOptions& o) {
  if (o.iterations == 0) throw InputError("pose refinement: iterations must be at least 1");
  if (!(o.end_distance_m > 0.0) || !(o.start_distance_m >= o.end_distance_m) || !std::isfinite(o.start_distance_m)) {
    throw InputError("pose refinement: distances must satisfy 0 < end_distance_m <= start_distance_m (finite)");
  }
  if (!(o.scan_voxel_m > 0.0) || !std::isfinite(o.scan_voxel_m)) {
    throw InputError("pose refinement: scan_voxel_m must be a positive number of metres");
  }
  if (!(o.normal_radius_m > 0.0) || o.normal_radius_m > o.start_distance_m) {
    throw InputError("pose refinement: normal_radius_m must be positive and at most start_distance_m");
  }
  if (o.max_points < 3) throw InputError("pose refinement: max_points must be at least 3");
  if (!(o.min_fitness >= 0.0 && o.min_fitness <= 1.0))
    throw InputError("pose refinement: min_fitness must be in [0, 1]");
  if (!(o.verify_below_fitness >= 0.0 && o.verify_below_fitness <= 1.0)) {
    throw InputError("pose refinement: verify_below_fitness must be in [0, 1]");
  }
  if (o.hypotheses < 1) throw InputError("pose refinement: hypotheses must be at least 1");
  if (o.alternatives_per_solve > 1000) throw InputError("pose refinement: alternatives_per_solve must be at most 1000");
}

PoseRefiner::PoseRefiner(const Eigen::Matrix3Xf& map_points, const RefineOptions& options)
    : map_(map_points.cast<double>()), options_(options), cell_(options.start_distance_m) {
  validateRefineOptions(options_);
  if (!map_.allFinite()) throw InputError("pose refinement: a map point is not finite");
  for (Eigen::Index i = 0; i < map_.cols(); ++i) {
    int64_t c[3];
    if (cellOf(map_.col(i), cell_, c)) cells_[key(c[0], c[1], c[2])].push_back(static_cast<uint32_t>(i));
  }
  computeNormals();
}

void PoseRefiner::computeNormals() {
  // The surface normal at each map point: the least-spread axis of its neighbours within the
  // normal radius; zero (the point is not used) where fewer than 5 neighbours or no clear plane.
  normals_ = Eigen::Matrix3Xd::Zero(3, map_.cols());
  const double r2 = options_.normal_radius_m * options_.normal_radius_m;
  for (Eigen::Index i = 0; i < map_.cols(); ++i) {
    const Eigen::Vector3d p = map_.col(i);
    int64_t c[3];
    if (!cellOf(p, cell_, c)) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    int n = 0;
    forEachInNeighbourCells(c, [&](uint32_t j) {
      const Eigen::Vector3d d = map_.col(j) - p;
      if (d.squaredNorm() > r2) return;
      sum += d;
      outer += d * d.transpose();
      ++n;
    });
    if (n < 5) continue;
    const Eigen::Vector3d mean = sum / n;
    const Eigen::Matrix3d cov = outer / n - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    // Eigenvalues ascending: a plane has one much smaller than the other two.
    if (eig.eigenvalues()(0) > 0.3 * eig.eigenvalues()(1)) continue;
    normals_.col(i) = eig.eigenvectors().col(0);
  }
}

int64_t PoseRefiner::nearest(const Eigen::Vector3d& p, double max_distance) const {
  int64_t c[3];
  if (!cellOf(p, cell_, c)) return -1;
  double best = max_distance * max_distance;
  int64_t found = -1;
  forEachInNeighbourCells(c, [&](uint32_t i) {
    const double d = (map_.col(i) - p).squaredNorm();
    if (d <= best) {
      best = d;
      found = i;
    }
  });
  return found;
}

Eigen::Matrix3Xd PoseRefiner::thin(std::span<const float> xyz, uint64_t count, double voxel, uint32_t max_points) {
  if (xyz.size() < 3 * count) throw Error("pose refinement: fewer coordinates than points");
  std::unordered_set<uint64_t> seen;
  std::vector<uint64_t> kept;
  for (uint64_t i = 0; i < count; ++i) {
    const Eigen::Vector3d p(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    int64_t c[3];
    if (!cellOf(p, voxel, c)) continue;
    if (seen.insert(key(c[0], c[1], c[2])).second) kept.push_back(i);
  }
  const uint64_t n = std::min<uint64_t>(kept.size(), max_points);
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(n));
  for (uint64_t j = 0; j < n; ++j) {
    const uint64_t i = kept[j * kept.size() / std::max<uint64_t>(n, 1)];
    out.col(static_cast<Eigen::Index>(j)) = Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  }
  return out;
}

RefinedPose PoseRefiner::refine(const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& initial) const {
  RefinedPose out;
  out.pose = initial;
  if (points.cols() < 3 || map_.cols() < 3) return out;
  Eigen::Isometry3d pose = initial;
  const uint32_t settle = std::max<uint32_t>(1, options_.iterations / 2);
  const double ratio = options_.end_distance_m / options_.start_distance_m;
  for (uint32_t it = 0; it < options_.iterations; ++it) {
    // Geometric shrink of the match distance, then held at the end distance.
    const double t = std::min(1.0, double(it) / double(settle));
    const double distance = options_.start_distance_m * std::pow(ratio, t);
    // Point-to-plane Gauss-Newton step on x = (rotation vector, translation) in the map frame:
    // residual n.(p - q), Jacobian (p x n, n). Points on planes slide along them freely, so
    // point-to-point ICP crawls where the scan is mostly ground; this converges in a few steps.
    Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    std::size_t m = 0;
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const Eigen::Vector3d p = pose * Eigen::Vector3d(points.col(i));
      const int64_t j = nearest(p, distance);
      if (j < 0) continue;
      const Eigen::Vector3d n = normals_.col(j);
      if (n.squaredNorm() == 0.0) continue;
      Eigen::Matrix<double, 6, 1> row;
      row << p.cross(n), n;
      const double r = n.dot(p - map_.col(j));
      h += row * row.transpose();
      g += row * r;
      ++m;
    }
    ++out.iterations;
    if (m < 6) break;
    // A little damping keeps directions the scan does not constrain (a flat ground) where they are.
    h.diagonal().array() += 1e-6 * h.trace() / 6.0 + 1e-12;
    const Eigen::Matrix<double, 6, 1> x = h.ldlt().solve(-g);
    if (!x.allFinite()) break;
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    const double angle = x.head<3>().norm();
    if (angle > 0) step.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
    step.translation() = x.tail<3>();
    pose = step * pose;
    if (it >= settle && x.tail<3>().norm() < 1e-5 && angle < 1e-6) break;
  }
  // Fitness of the final pose at the end distance.
  std::size_t near = 0;
  double sum_sq = 0.0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d p = pose * Eigen::Vector3d(points.col(i));
    const int64_t j = nearest(p, options_.end_distance_m);
    if (j < 0) continue;
    ++near;
    sum_sq += (map_.col(j) - p).squaredNorm();
  }
  out.fitness = double(near) / double(points.cols());
  out.rmse_m = near ? std::sqrt(sum_sq / double(near)) : 0.0;
  if (out.fitness >= options_.min_fitness && pose.matrix().allFinite()) {
    out.pose = pose;
    out.accepted = true;
  }
  return out;
}

VerifiedPose PoseRefiner::refineBest(const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& first,
                                     std::span<const Eigen::Isometry3d> runners_up) const {
  VerifiedPose out;
  out.refined = refine(points, first);
  out.poses_refined = 1;
  if (out.refined.fitness >= options_.verify_below_fitness) return out;
  for (std::size_t k = 0; k < runners_up.size() && out.poses_refined < options_.hypotheses; ++k) {
    const RefinedPose other = refine(points, runners_up[k]);
    ++out.poses_refined;
    // A runner-up replaces the first only when it lies on the map itself: between two poses that
    // both lie badly, a higher fitness says little (measured on balm-val: without this rule a
    // 1.2 m pose gave way to a 15.6 m one, fitness 0.47 -> 0.55).
    if (other.accepted && other.fitness >= options_.verify_below_fitness && other.fitness > out.refined.fitness) {
      out.refined = other;
      out.runner_up = static_cast<int64_t>(k);
    }
  }
  return out;
}

}  // namespace lightloc::localize
