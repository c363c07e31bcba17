// Where the static objects of the street stand: buildings, street lights, signs, trees and the
// parking slots. Plain data, drawn once from the scene seed and shared by all drives; what
// changes between drives (which slots hold a car, the leaves) is decided in world.cpp.
#pragma once

#include "lightloc/sim/scene_config.h"
#include "lightloc/sim/street_layout.h"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace lightloc::data::sim {

// A block with a relief facade. Local frame: x along the street, y away from it, z up.
struct BuildingSpec {
  Eigen::Vector3d front_centre;  // middle of the facade's foot
  double yaw = 0.0;              // heading of the local x axis
  double width = 10.0, depth = 10.0, height = 10.0;
  double floor_height = 3.2;
  double bay_width = 3.5;  // spacing of the pilasters
  float reflectivity = 0.4f;
};

// A street light: a pole with an arm reaching over the road.
struct PoleSpec {
  Eigen::Vector3d base;
  double height = 8.0;
  double arm_yaw = 0.0;  // the arm's horizontal direction
  double arm_length = 2.0;
};

// A traffic sign: a post and a square or diamond plate facing the oncoming traffic.
struct SignSpec {
  Eigen::Vector3d base;
  double facing_yaw = 0.0;  // direction the plate's front faces
  double post_height = 2.2;
  double plate_size = 0.7;
  bool diamond = false;
};

// A tree: trunk plus an ellipsoidal canopy filled with leaf clusters (see world.cpp).
struct TreeSpec {
  uint64_t id = 0;
  Eigen::Vector3d base;
  double trunk_radius = 0.2, trunk_height = 3.0;
  Eigen::Vector3d canopy_radii{3.0, 3.0, 2.5};
};

// A place where a car may be parked, along the curb.
struct ParkingSlot {
  uint64_t id = 0;
  double s = 0.0;  // arc length of the slot centre on the reference route
  Side side = Side::kRight;
  double length = 6.5;
};

struct RoadsideLayout {
  std::vector<BuildingSpec> buildings;
  std::vector<PoleSpec> poles;
  std::vector<SignSpec> signs;
  std::vector<TreeSpec> trees;
  std::vector<ParkingSlot> slots;
};

// Places the static objects on both sides of [s_begin, s_end], keeping them clear of the street
// on the inside of bends. Deterministic in `seed`.
RoadsideLayout planRoadside(const StreetLayout& layout, const DensityConfig& density, double s_begin, double s_end,
                            uint64_t seed);

}  // namespace lightloc::data::sim
