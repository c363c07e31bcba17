// Weighted Kabsch: centroids, cross-covariance, SVD, reflection guard.
#include "lightloc/localize/rigid_fit.h"

#include "base/error.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <string>

namespace lightloc::localize {
namespace {

// Weighted centroid and centred scatter-style sums are formed relative to the first column so
// that UTM-sized coordinates (~5e6 m) do not lose their centimetres to cancellation.
Eigen::Vector3d weightedCentroid(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& w, double weight_sum,
                                 const Eigen::Vector3d& origin) {
  const Eigen::Vector3d local = (points.colwise() - origin) * w;
  return origin + local / weight_sum;
}

Eigen::VectorXd clampedWeights(const Eigen::VectorXd& weights, Eigen::Index n) {
  if (weights.size() == 0) return Eigen::VectorXd::Ones(n);
  return weights.cwiseMax(0.0);
}

}  // namespace

bool spansPlane(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& weights) {
  const Eigen::Index n = points.cols();
  if (n < 3) return false;
  const Eigen::VectorXd w = clampedWeights(weights, n);
  const double weight_sum = w.sum();
  if (!(weight_sum > 0.0)) return false;
  const Eigen::Vector3d centroid = weightedCentroid(points, w, weight_sum, points.col(0));
  const Eigen::Matrix3Xd centred = points.colwise() - centroid;
  const Eigen::Matrix3d scatter = centred * w.asDiagonal() * centred.transpose() / weight_sum;
  const Eigen::Vector3d eig =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter, Eigen::EigenvaluesOnly).eigenvalues();  // ascending
  const double along_line = eig(2);
  const double across_line = std::max(eig(1), 0.0);
  if (!(along_line > 0.0)) return false;
  return std::sqrt(across_line / along_line) > kCollinearRelativeSpread;
}

RigidFit fitRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const Eigen::VectorXd& weights) {
  RigidFit fit;
  const Eigen::Index n = source.cols();
  if (target.cols() != n || (weights.size() != 0 && weights.size() != n)) {
    throw InputError("fitRigid: " + std::to_string(n) + " source points, " + std::to_string(target.cols()) +
                     " target points and " + std::to_string(weights.size()) + " weights do not match");
  }
  if (!weights.allFinite()) throw InputError("fitRigid: a weight is NaN or infinite");
  if (n == 0) return fit;
  const Eigen::VectorXd w = clampedWeights(weights, n);
  const double weight_sum = w.sum();
  if (!(weight_sum > 0.0)) return fit;

  const Eigen::Vector3d source_centroid = weightedCentroid(source, w, weight_sum, source.col(0));
  const Eigen::Vector3d target_centroid = weightedCentroid(target, w, weight_sum, target.col(0));
  const Eigen::Matrix3Xd source_centred = source.colwise() - source_centroid;
  const Eigen::Matrix3Xd target_centred = target.colwise() - target_centroid;
  const Eigen::Matrix3d covariance = source_centred * w.asDiagonal() * target_centred.transpose();

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  // Eigen orders singular values descending, so the guard acts on the least constrained axis.
  Eigen::Vector3d signs(1.0, 1.0, (v * u.transpose()).determinant() < 0.0 ? -1.0 : 1.0);
  const Eigen::Matrix3d rotation = v * signs.asDiagonal() * u.transpose();

  fit.pose.linear() = rotation;
  fit.pose.translation() = target_centroid - rotation * source_centroid;
  fit.degenerate = !spansPlane(source, w) || !spansPlane(target, w);
  return fit;
}

}  // namespace lightloc::localize
