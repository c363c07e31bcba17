// Gauss-Newton point-to-point ICP with a Geman-McClure kernel against a VoxelHashMap.
#include "lightloc/slam/icp_registration.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <thread>

namespace lightloc::slam {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

struct NormalEquations {
  Matrix6d JTJ = Matrix6d::Zero();
  Vector6d JTr = Vector6d::Zero();
  int correspondences = 0;
};

// Accumulates the weighted normal equations of source points [begin, end): each point is paired
// with its nearest map point, pairs farther than the threshold are outliers and skipped.
NormalEquations accumulate(const std::vector<Eigen::Vector3d>& points, std::size_t begin, std::size_t end,
                           const VoxelHashMap& map, double max_d2, double kernel) {
  NormalEquations eq;
  for (std::size_t i = begin; i < end; ++i) {
    const Eigen::Vector3d& s = points[i];
    const auto [target, d2] = map.nearest(s);
    if (d2 >= max_d2) continue;
    const Eigen::Vector3d residual = s - target;
    // Jacobian of (exp(dx) * s - target) at dx = 0 is [I, -hat(s)].
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>().setIdentity();
    J.rightCols<3>() = -hat(s);
    const double r2 = residual.squaredNorm();
    // Geman-McClure weight k^2 / (k + r^2)^2 with KISS-ICP's scaling (k is a length, r^2 an area).
    const double weight = kernel * kernel / ((kernel + r2) * (kernel + r2));
    eq.JTJ.noalias() += J.transpose() * weight * J;
    eq.JTr.noalias() += J.transpose() * weight * residual;
    ++eq.correspondences;
  }
  return eq;
}

// Builds the normal equations, splitting the points over `threads` workers; the partial sums are
// added in a fixed order so the result does not depend on scheduling.
NormalEquations buildSystem(const std::vector<Eigen::Vector3d>& points, const VoxelHashMap& map, double max_d2,
                            double kernel, int threads) {
  const std::size_t n = points.size();
  const int workers = std::max(1, std::min<int>(threads, static_cast<int>(n / 512) + 1));
  if (workers == 1) return accumulate(points, 0, n, map, max_d2, kernel);
  std::vector<NormalEquations> partial(workers);
  {
    std::vector<std::jthread> pool;
    for (int w = 1; w < workers; ++w) {
      pool.emplace_back(
          [&, w] { partial[w] = accumulate(points, n * w / workers, n * (w + 1) / workers, map, max_d2, kernel); });
    }
    partial[0] = accumulate(points, 0, n / workers, map, max_d2, kernel);
  }
  NormalEquations total;
  for (const auto& p : partial) {
    total.JTJ += p.JTJ;
    total.JTr += p.JTr;
    total.correspondences += p.correspondences;
  }
  return total;
}

}  // namespace

Eigen::Isometry3d se3Exp(const Vector6d& twist) {
  const Eigen::Vector3d rho = twist.head<3>();
  const Eigen::Vector3d omega = twist.tail<3>();
  const double theta = omega.norm();
  const Eigen::Matrix3d W = hat(omega);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (theta > 0.0) T.linear() = Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
  // V = I + (1 - cos t)/t^2 W + (t - sin t)/t^3 W^2; its Taylor series avoids cancellation for small t.
  Eigen::Matrix3d V;
  if (theta < 1e-4) {
    V = Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  } else {
    const double t2 = theta * theta;
    V = Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / t2 * W +
        (theta - std::sin(theta)) / (t2 * theta) * W * W;
  }
  T.translation() = V * rho;
  return T;
}

Eigen::Isometry3d alignPointsToMap(const std::vector<Eigen::Vector3d>& source, const VoxelHashMap& map,
                                   const Eigen::Isometry3d& initial_guess, double max_correspondence_distance,
                                   double kernel_scale, const IcpSolverOptions& options) {
  if (map.empty() || source.empty()) return initial_guess;
  std::vector<Eigen::Vector3d> points(source.size());
  for (std::size_t i = 0; i < source.size(); ++i) points[i] = initial_guess * source[i];
  const double max_d2 = max_correspondence_distance * max_correspondence_distance;
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const NormalEquations eq = buildSystem(points, map, max_d2, kernel_scale, options.num_threads);
    // Fewer than 6 pairs cannot constrain a 6-DoF motion: keep the estimate so far.
    if (eq.correspondences < 6) break;
    const Vector6d dx = eq.JTJ.ldlt().solve(-eq.JTr);
    if (!dx.allFinite()) break;
    const Eigen::Isometry3d step = se3Exp(dx);
    for (auto& p : points) p = step * p;
    correction = step * correction;
    if (dx.norm() < options.convergence_criterion) break;
  }
  return correction * initial_guess;
}

}  // namespace lightloc::slam
