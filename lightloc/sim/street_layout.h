// The street's cross-section placed along the reference route: where lanes, curbs, sidewalks and
// building lines lie, and the height of the ground anywhere in the corridor.
#pragma once

#include "lightloc/sim/arc_path.h"
#include "lightloc/sim/scene_config.h"

#include <cstdint>

namespace lightloc::data::sim {

// Left (+1) or right (-1) of the road centre line, looking along the reference route.
enum class Side : int { kRight = -1, kLeft = 1 };

class StreetLayout {
 public:
  // `reference` runs along the ego lane of drive 1, `route_height_m` above the road surface.
  StreetLayout(ArcPath reference, double route_height_m, const StreetConfig& street, uint64_t seed);

  const ArcPath& reference() const { return reference_; }
  const StreetConfig& config() const { return street_; }

  // Lateral offset from the reference route of a distance `d` outward from the road centre on `side`.
  double lateralOf(Side side, double d) const { return centre_offset_ + static_cast<int>(side) * d; }
  // Distances outward from the road centre: outer edge of the lanes, curb face, sidewalk outer edge.
  double lanesEdge() const { return street_.lanes_per_side * street_.lane_width_m; }
  double curbEdge() const { return lanesEdge() + street_.parking_width_m; }
  double sidewalkEdge() const { return curbEdge() + street_.sidewalk_width_m; }
  double buildingLine() const { return sidewalkEdge() + street_.building_setback_m; }

  // The road surface height at arc length `s` on the road centre.
  double roadHeight(double s) const;
  // The sidewalk surface height at arc length `s` (the curb's height above the cambered road edge).
  double sidewalkHeight(double s) const;
  // A world point at arc length `s`, `lateral` metres left of the reference route, `z` above the road.
  Eigen::Vector3d at(double s, double lateral, double z) const;
  // Height of the ground (road, sidewalk or terrain) at a horizontal position.
  double groundHeight(const Eigen::Vector2d& xy) const { return groundHeight(xy, reference_.project(xy)); }
  // The same, measured from a chosen pass of the reference (`on_reference`, xy's projection on it),
  // for a place the route passes more than once.
  double groundHeight(const Eigen::Vector2d& xy, const PathProjection& on_reference) const;
  // The uneven terrain offset (metres) at a horizontal position, zero next to the sidewalk.
  double terrainRelief(const Eigen::Vector2d& xy, double distance_from_centre) const;
  // Distance from the road centre line of `xy`, allowing for folds on the inside of bends.
  double distanceFromCentre(const Eigen::Vector2d& xy) const;

 private:
  double valueNoise(const Eigen::Vector2d& xy, double cell_m, uint64_t octave) const;

  ArcPath reference_;
  double route_height_m_;
  StreetConfig street_;
  uint64_t seed_;
  double centre_offset_;  // road centre line, metres left of the reference route
};

// Road camber: the surface falls by this fraction of the distance from the centre line.
inline constexpr double kRoadCamber = 0.02;

}  // namespace lightloc::data::sim
