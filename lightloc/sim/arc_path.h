// A route as a smooth curve parametrised by travelled distance: positions, headings and times at
// any arc length, and the projection of a point onto the curve (arc length and lateral offset).
#pragma once

#include "lightloc/sim/route_file.h"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace lightloc::data::sim {

// Where a point lies relative to a path.
struct PathProjection {
  double s = 0.0;         // arc length of the closest point of the path
  double lateral = 0.0;   // signed horizontal offset, positive to the left of travel
  double distance = 0.0;  // horizontal distance to the path
};

class ArcPath {
 public:
  // Resamples `points` every `step_m` of travelled distance (standstills collapse to one sample),
  // then smooths out the positioning jitter. Throws InputError if the route moves < 2 steps.
  ArcPath(const std::vector<RoutePoint>& points, double step_m = 0.5);

  double length() const { return step_ * static_cast<double>(positions_.size() - 1); }
  // The smoothed position at arc length `s` (clamped to the path).
  Eigen::Vector3d position(double s) const;
  // The unit direction of travel at `s`, including the slope.
  Eigen::Vector3d tangent(double s) const;
  // The horizontal unit vector pointing to the left of travel at `s`.
  Eigen::Vector3d left(double s) const;
  // Seconds since the route's start when the vehicle passed `s`.
  double time(double s) const;
  // The closest point of the path to `xy` in the horizontal plane.
  PathProjection project(const Eigen::Vector2d& xy) const;
  // The closest point of every pass of the path within `radius_m` of `xy`, by increasing arc
  // length: where a route comes back to a place, the globally closest pass may not be the one a
  // caller is following.
  std::vector<PathProjection> projectAll(const Eigen::Vector2d& xy, double radius_m) const;
  // Horizontal distance from `xy` to the path.
  double distance(const Eigen::Vector2d& xy) const { return project(xy).distance; }

 private:
  struct Index;
  // The closest point to `xy` on the two segments around sample `nearest`.
  PathProjection refine(const Eigen::Vector2d& xy, size_t nearest) const;

  double step_ = 0.5;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<double> times_;
  std::shared_ptr<const Index> index_;  // k-d tree over a copy of positions_, shared by copies
};

}  // namespace lightloc::data::sim
