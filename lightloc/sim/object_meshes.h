// Triangle models of the things in the street: relief-facade buildings, cars, pedestrians,
// street lights, signs and tree trunks.
#pragma once

#include "lightloc/sim/roadside_layout.h"
#include "lightloc/sim/triangle_mesh.h"

namespace lightloc::data::sim {

// Body dimensions and paint of one vehicle.
struct CarShape {
  double length = 4.5, width = 1.8, height = 1.5;
  float paint = 0.5f;
};

// Draws a car, SUV or van shape from a uniform number `u` in [0, 1) and a paint draw `v`.
CarShape carShapeFor(double u, double v);

// Appends a building: main block, pilasters and floor cornices on the street facade, parapet.
void addBuilding(const BuildingSpec& building, TriangleMesh& mesh);
// Appends a car whose footprint centre stands at `ground` heading `yaw`; `kind` tells parked from moving.
void addCar(const Eigen::Vector3d& ground, double yaw, const CarShape& shape, SurfaceKind kind, TriangleMesh& mesh);
// Appends a walking person of height `height` standing at `ground`, facing `yaw`.
void addPedestrian(const Eigen::Vector3d& ground, double yaw, double height, TriangleMesh& mesh);
// Appends a street light.
void addStreetLight(const PoleSpec& pole, TriangleMesh& mesh);
// Appends a traffic sign.
void addSign(const SignSpec& sign, TriangleMesh& mesh);
// Appends a tree's trunk (the canopy's leaves vary per drive and are built by the world).
void addTrunk(const TreeSpec& tree, TriangleMesh& mesh);

}  // namespace lightloc::data::sim
