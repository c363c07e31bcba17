// Pose constructions shared by the readers.
#include "lightloc/data/pose_math.h"

#include "base/error.h"

#include <Eigen/SVD>

#include <cstdio>

namespace lightloc::data {

void checkTranslation(const Eigen::Vector3d& t, const std::string& where) {
  if (!t.allFinite()) throw InputError(where + ": translation has NaN or infinite entries");
  if (t.cwiseAbs().maxCoeff() > kMaxPoseCoordinate) {
    char text[96];
    std::snprintf(text, sizeof text, "(%.3g, %.3g, %.3g)", t.x(), t.y(), t.z());
    throw InputError(where + ": translation " + text + " is beyond +-1e8 m on an axis (a corrupt number?)");
  }
}

Eigen::Isometry3d poseFromXyzRpy(double x, double y, double z, double roll, double pitch, double yaw) {
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = r;
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m, const std::string& where) {
  if (!m.allFinite()) throw InputError(where + ": rotation has NaN or infinite entries");
  const double deviation = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (deviation > 1e-2 || m.determinant() <= 0.0) {
    throw InputError(where + ": not a rotation (|R^T R - I| = " + std::to_string(deviation) +
                     ", det = " + std::to_string(m.determinant()) + ")");
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

Eigen::Isometry3d poseFromRowMajor3x4(const double* values, const std::string& where) {
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) r(row, col) = values[row * 4 + col];
    t(row) = values[row * 4 + 3];
  }
  checkTranslation(t, where);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = nearestRotation(r, where);
  pose.translation() = t;
  return pose;
}

Eigen::Isometry3d poseFromRotationThenTranslation(const double* values, const std::string& where) {
  Eigen::Matrix3d r;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) r(row, col) = values[row * 3 + col];
  }
  const Eigen::Vector3d t(values[9], values[10], values[11]);
  checkTranslation(t, where);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = nearestRotation(r, where);
  pose.translation() = t;
  return pose;
}

Eigen::Isometry3d interpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s) {
  const Eigen::Quaterniond qa(a.linear());
  const Eigen::Quaterniond qb(b.linear());
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = qa.slerp(s, qb).toRotationMatrix();  // Eigen's slerp takes the short arc
  pose.translation() = (1.0 - s) * a.translation() + s * b.translation();
  return pose;
}

}  // namespace lightloc::data
