// Pose constructions the dataset formats use (Euler conventions, 3x4 rows, interpolation).
// All double precision: world positions of real datasets are UTM-sized.
#pragma once

#include <Eigen/Geometry>

#include <string>

namespace lightloc::data {

// The largest |x|, |y| or |z| of a pose's translation, in metres: beyond any map frame's coordinates
// (UTM, ECEF and local frames are all within 1e7 m), so a larger value is a corrupt number.
constexpr double kMaxPoseCoordinate = 1e8;

// Throws InputError "<where>: translation ... beyond ..." for a NaN, infinite or |t_i| > kMaxPoseCoordinate.
void checkTranslation(const Eigen::Vector3d& t, const std::string& where);

// The Robotcar SDK / NCLT convention (build_se3_transform): R = Rz(yaw) * Ry(pitch) * Rx(roll), radians.
Eigen::Isometry3d poseFromXyzRpy(double x, double y, double z, double roll, double pitch, double yaw);

// The nearest rotation (SVD) to `m`; throws InputError "<where>: not a rotation" when `m` is not
// within 1e-2 of orthonormal with determinant +1 (text files round rotations to a few digits).
Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m, const std::string& where);

// The pose of a row-major 3x4 [R | t] (12 values, as in KITTI poses.txt), R re-orthonormalised.
Eigen::Isometry3d poseFromRowMajor3x4(const double* values, const std::string& where);

// The pose with rotation `r` (row-major 9 values) and translation `t` (QEOxford's R-then-t rows).
Eigen::Isometry3d poseFromRotationThenTranslation(const double* values, const std::string& where);

// Interpolates between poses: linear in position, slerp in rotation; s = 0 gives a, s = 1 gives b.
Eigen::Isometry3d interpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s);

}  // namespace lightloc::data
