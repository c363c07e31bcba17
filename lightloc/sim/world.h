// The static world one drive sees: the street and roadside objects shared by all drives, plus
// what changes between drives (which parking slots hold which car, part of the foliage).
#pragma once

#include "lightloc/sim/object_meshes.h"
#include "lightloc/sim/roadside_layout.h"
#include "lightloc/sim/scene_config.h"
#include "lightloc/sim/street_layout.h"
#include "lightloc/sim/triangle_mesh.h"

#include <vector>

namespace lightloc::data::sim {

// A car standing in a parking slot during one drive.
struct ParkedCar {
  uint64_t slot_id = 0;
  Eigen::Vector3d ground;
  double yaw = 0.0;
  CarShape shape;
};

// One cluster of leaves in a canopy (meshed as a small tetrahedron).
struct LeafCluster {
  Eigen::Vector3d centre;
  double yaw = 0.0, tilt = 0.0, size = 0.4;
};

class World {
 public:
  // Plans and meshes everything that never changes along [s_begin, s_end] of `layout`'s route.
  World(const StreetLayout& layout, const DensityConfig& density, const ChangeConfig& changes, double s_begin,
        double s_end, uint64_t seed);

  // The whole static mesh drive number `drive` (0-based) sees.
  TriangleMesh staticMesh(int drive) const;
  // The cars parked during drive `drive`.
  std::vector<ParkedCar> parkedCars(int drive) const;
  // The leaf clusters of tree `tree` during drive `drive`.
  std::vector<LeafCluster> leaves(const TreeSpec& tree, int drive) const;

  const RoadsideLayout& roadside() const { return roadside_; }
  const TriangleMesh& sharedMesh() const { return shared_; }

 private:
  const StreetLayout& layout_;
  DensityConfig density_;
  ChangeConfig changes_;
  uint64_t seed_;
  RoadsideLayout roadside_;
  TriangleMesh shared_;  // street, buildings, poles, signs, trunks
};

}  // namespace lightloc::data::sim
