// The invariant every pose reader's result must hold, checked by the pose and HDF5 targets.
#pragma once

#include "lightloc/data/pose_math.h"
#include "tests/fuzz/fuzz_support.h"

#include <Eigen/Geometry>

#include <string>

namespace lightloc::fuzz {

// Aborts unless `pose` has a rotation (orthonormal, det +1) and a finite translation within kMaxPoseCoordinate.
inline void checkPose(const Eigen::Isometry3d& pose, const std::string& reader) {
  const Eigen::Matrix3d r = pose.linear();
  const bool rotation = r.allFinite() &&
                        (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
                        r.determinant() > 0.0;
  const Eigen::Vector3d t = pose.translation();
  if (!rotation) fail(reader + ": returned a pose whose rotation is not one");
  if (!t.allFinite() || t.cwiseAbs().maxCoeff() > data::kMaxPoseCoordinate) {
    fail(reader + ": returned a non-finite or absurd translation");
  }
}

}  // namespace lightloc::fuzz
