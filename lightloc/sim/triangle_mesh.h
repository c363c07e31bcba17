// Triangle soup the ray caster consumes, with what each triangle is made of, plus builders for
// the primitive shapes the world is assembled from (quads, boxes, cylinders, leaf tetrahedra).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <vector>

namespace lightloc::data::sim {

// What a surface is; used for intensities and for checking the world in tests.
enum class SurfaceKind : uint8_t {
  kRoad,
  kLaneMarking,
  kCurb,
  kSidewalk,
  kTerrain,
  kBuilding,
  kPole,
  kSign,
  kTrunk,
  kFoliage,
  kParkedCar,
  kMovingCar,
  kPedestrian,
};

// A material: its kind and its diffuse reflectivity in [0, 1] (drives the return intensity).
struct Surface {
  SurfaceKind kind;
  float reflectivity;
};

class TriangleMesh {
 public:
  // Adds one triangle (counter-clockwise seen from outside; the caster ignores facing).
  void addTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, Surface surface);
  // Adds the quad a-b-c-d as two triangles.
  void addQuad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& d,
               Surface surface);
  // Adds a closed box with the given centre, orientation and half extents.
  void addBox(const Eigen::Vector3d& center, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& half_extents,
              Surface surface);
  // Adds a vertical cylinder (side and top) standing on `base`.
  void addCylinder(const Eigen::Vector3d& base, double radius, double height, int segments, Surface surface);
  // Adds a tetrahedron of edge ~`size` around `center`, rotated by `rotation` (a leaf cluster).
  void addTetrahedron(const Eigen::Vector3d& center, const Eigen::Matrix3d& rotation, double size, Surface surface);
  // Appends all triangles of `other`.
  void append(const TriangleMesh& other);

  size_t triangleCount() const { return triangles_.size(); }
  const std::vector<Eigen::Vector3f>& vertices() const { return vertices_; }
  const std::vector<std::array<uint32_t, 3>>& triangles() const { return triangles_; }
  const std::vector<Surface>& surfaces() const { return surfaces_; }

 private:
  uint32_t addVertex(const Eigen::Vector3d& v);

  std::vector<Eigen::Vector3f> vertices_;  // float: the world is shifted near the origin first
  std::vector<std::array<uint32_t, 3>> triangles_;
  std::vector<Surface> surfaces_;  // one per triangle
};

// A rotation whose x axis is the horizontal heading `yaw_rad` and whose z axis is up.
Eigen::Matrix3d yawRotation(double yaw_rad);

}  // namespace lightloc::data::sim
