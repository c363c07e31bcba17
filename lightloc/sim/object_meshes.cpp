// Object models, built from boxes and cylinders: coarse, but with the silhouettes and the
// reflectivity contrasts a LiDAR sees.
#include "lightloc/sim/object_meshes.h"

#include <cmath>

namespace lightloc::data::sim {

namespace {

constexpr float kGlass = 0.08f;  // windows return little
constexpr float kTyre = 0.05f;
constexpr float kMetal = 0.45f;
constexpr float kRetroReflector = 0.95f;

}  // namespace

CarShape carShapeFor(double u, double v) {
  CarShape shape;
  if (u < 0.65) {
    shape = {4.2 + 0.6 * u, 1.75, 1.45, 0.5f};
  } else if (u < 0.9) {
    shape = {4.7, 1.9, 1.75, 0.5f};  // SUV
  } else {
    shape = {5.4, 2.0, 2.3, 0.5f};  // van
  }
  shape.paint = static_cast<float>(0.15 + 0.7 * v);
  return shape;
}

void addBuilding(const BuildingSpec& b, TriangleMesh& mesh) {
  const Eigen::Matrix3d r = yawRotation(b.yaw);
  const Surface wall{SurfaceKind::kBuilding, b.reflectivity};
  const Surface trim{SurfaceKind::kBuilding, std::min(1.0f, b.reflectivity + 0.15f)};
  auto local = [&](double x, double y, double z) -> Eigen::Vector3d {
    return b.front_centre + r * Eigen::Vector3d(x, y, z);
  };
  const double half_w = 0.5 * b.width;
  // The main block, whose front face is the facade plane y = 0.
  mesh.addBox(local(0, 0.5 * b.depth, 0.5 * b.height), r, Eigen::Vector3d(half_w, 0.5 * b.depth, 0.5 * b.height), wall);
  // Pilasters stand proud of the facade by 0.3 m; the recesses between them read as window bays.
  const int bays = std::max(1, static_cast<int>(std::round(b.width / b.bay_width)));
  for (int i = 0; i <= bays; ++i) {
    const double x = -half_w + b.width * i / bays;
    mesh.addBox(local(x, -0.15, 0.5 * b.height), r, Eigen::Vector3d(0.2, 0.15, 0.5 * b.height), trim);
  }
  // A cornice at each floor.
  const int floors = static_cast<int>(b.height / b.floor_height);
  for (int f = 1; f <= floors; ++f) {
    mesh.addBox(local(0, -0.1, f * b.floor_height), r, Eigen::Vector3d(half_w, 0.1, 0.12), trim);
  }
  // Windows: dark glass panes set 0.05 m into each bay of every floor.
  for (int f = 0; f < floors; ++f) {
    for (int i = 0; i < bays; ++i) {
      const double x0 = -half_w + b.width * i / bays + 0.5, x1 = -half_w + b.width * (i + 1) / bays - 0.5;
      const double z0 = f * b.floor_height + 0.9, z1 = (f + 1) * b.floor_height - 0.4;
      if (x1 <= x0 || z1 <= z0) continue;
      mesh.addQuad(local(x0, -0.05, z0), local(x1, -0.05, z0), local(x1, -0.05, z1), local(x0, -0.05, z1),
                   {SurfaceKind::kBuilding, kGlass});
    }
  }
  // A parapet around the roof.
  mesh.addBox(local(0, 0.15, b.height + 0.4), r, Eigen::Vector3d(half_w, 0.15, 0.4), trim);
}

void addCar(const Eigen::Vector3d& ground, double yaw, const CarShape& shape, SurfaceKind kind, TriangleMesh& mesh) {
  const Eigen::Matrix3d r = yawRotation(yaw);
  const Surface paint{kind, shape.paint};
  const double clearance = 0.3, body = 0.55 * (shape.height - clearance);
  auto local = [&](double x, double y, double z) -> Eigen::Vector3d { return ground + r * Eigen::Vector3d(x, y, z); };
  mesh.addBox(local(0, 0, clearance + 0.5 * body), r,
              Eigen::Vector3d(0.5 * shape.length, 0.5 * shape.width, 0.5 * body), paint);
  const double cabin = shape.height - clearance - body;
  mesh.addBox(local(-0.05 * shape.length, 0, clearance + body + 0.5 * cabin), r,
              Eigen::Vector3d(0.3 * shape.length, 0.45 * shape.width, 0.5 * cabin), {kind, kGlass});
  for (double x : {-0.32, 0.32}) {
    for (double y : {-0.42, 0.42}) {
      mesh.addBox(local(x * shape.length, y * shape.width, 0.33), r, Eigen::Vector3d(0.33, 0.1, 0.33), {kind, kTyre});
    }
  }
}

void addPedestrian(const Eigen::Vector3d& ground, double yaw, double height, TriangleMesh& mesh) {
  const Eigen::Matrix3d r = yawRotation(yaw);
  const Surface clothes{SurfaceKind::kPedestrian, 0.3f};
  auto local = [&](double x, double y, double z) -> Eigen::Vector3d { return ground + r * Eigen::Vector3d(x, y, z); };
  const double legs = 0.47 * height, torso = 0.35 * height, head = height - legs - torso;
  mesh.addBox(local(0, 0, 0.5 * legs), r, Eigen::Vector3d(0.12, 0.17, 0.5 * legs), clothes);
  mesh.addBox(local(0, 0, legs + 0.5 * torso), r, Eigen::Vector3d(0.13, 0.23, 0.5 * torso), clothes);
  mesh.addBox(local(0, 0, legs + torso + 0.5 * head), r, Eigen::Vector3d(0.1, 0.09, 0.5 * head),
              {SurfaceKind::kPedestrian, 0.4f});
}

void addStreetLight(const PoleSpec& pole, TriangleMesh& mesh) {
  const Surface metal{SurfaceKind::kPole, kMetal};
  mesh.addCylinder(pole.base, 0.12, pole.height, 8, metal);
  const Eigen::Matrix3d r = yawRotation(pole.arm_yaw);
  const Eigen::Vector3d arm_centre = pole.base + r * Eigen::Vector3d(0.5 * pole.arm_length, 0, pole.height - 0.1);
  mesh.addBox(arm_centre, r, Eigen::Vector3d(0.5 * pole.arm_length, 0.06, 0.06), metal);
  const Eigen::Vector3d lamp = pole.base + r * Eigen::Vector3d(pole.arm_length, 0, pole.height - 0.25);
  mesh.addBox(lamp, r, Eigen::Vector3d(0.35, 0.18, 0.1), metal);
}

void addSign(const SignSpec& sign, TriangleMesh& mesh) {
  mesh.addCylinder(sign.base, 0.04, sign.post_height + sign.plate_size, 6, {SurfaceKind::kPole, kMetal});
  // The plate's normal is the facing direction; its local y axis runs across it.
  const Eigen::Matrix3d r = yawRotation(sign.facing_yaw);
  const Eigen::Vector3d centre = sign.base + r * Eigen::Vector3d(0.05, 0, sign.post_height + 0.5 * sign.plate_size);
  const double h = 0.5 * sign.plate_size;
  const Surface face{SurfaceKind::kSign, kRetroReflector};
  auto at = [&](double y, double z) -> Eigen::Vector3d { return centre + r * Eigen::Vector3d(0, y, z); };
  if (sign.diamond) {
    mesh.addQuad(at(0, -h * 1.2), at(h * 1.2, 0), at(0, h * 1.2), at(-h * 1.2, 0), face);
  } else {
    mesh.addQuad(at(-h, -h), at(h, -h), at(h, h), at(-h, h), face);
  }
}

void addTrunk(const TreeSpec& tree, TriangleMesh& mesh) {
  mesh.addCylinder(tree.base - Eigen::Vector3d(0, 0, 0.2), tree.trunk_radius,
                   tree.trunk_height + 0.2 + 0.5 * tree.canopy_radii.z(), 8, {SurfaceKind::kTrunk, 0.2f});
}

}  // namespace lightloc::data::sim
