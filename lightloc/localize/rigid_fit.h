// Closed-form rigid alignment (weighted Kabsch / Umeyama without scale) of two point sets.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lightloc::localize {

// A rigid fit `target ~ pose * source`; `degenerate` is set when the points do not pin down a
// unique rotation (fewer than 3 effective points, or all on one line), in which case `pose` must
// not be trusted.
struct RigidFit {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  bool degenerate = true;
};

// Relative spread below which a point set counts as collinear: the RMS distance from the best
// line, divided by the RMS distance from the centroid along that line.
inline constexpr double kCollinearRelativeSpread = 1e-6;

// Least-squares rotation and translation with det(R) = +1 (the reflection guard flips the axis of
// the smallest singular value) that maps source columns onto target columns. `weights` is empty
// (all 1) or one non-negative weight per column; negative weights count as 0, as in the reference.
// Throws InputError when the column counts differ or a weight is not finite.
RigidFit fitRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                  const Eigen::VectorXd& weights = Eigen::VectorXd());

// True when the (weighted) points span a plane, i.e. are neither coincident nor collinear.
bool spansPlane(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& weights = Eigen::VectorXd());

}  // namespace lightloc::localize
