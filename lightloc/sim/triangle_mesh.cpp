// Primitive shapes as triangles.
#include "lightloc/sim/triangle_mesh.h"

#include <cmath>

namespace lightloc::data::sim {

uint32_t TriangleMesh::addVertex(const Eigen::Vector3d& v) {
  vertices_.push_back(v.cast<float>());
  return static_cast<uint32_t>(vertices_.size() - 1);
}

void TriangleMesh::addTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                               Surface surface) {
  triangles_.push_back({addVertex(a), addVertex(b), addVertex(c)});
  surfaces_.push_back(surface);
}

void TriangleMesh::addQuad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                           const Eigen::Vector3d& d, Surface surface) {
  const uint32_t ia = addVertex(a), ib = addVertex(b), ic = addVertex(c), id = addVertex(d);
  triangles_.push_back({ia, ib, ic});
  triangles_.push_back({ia, ic, id});
  surfaces_.push_back(surface);
  surfaces_.push_back(surface);
}

void TriangleMesh::addBox(const Eigen::Vector3d& center, const Eigen::Matrix3d& rotation,
                          const Eigen::Vector3d& half_extents, Surface surface) {
  std::array<Eigen::Vector3d, 8> corner;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d sign((i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0);
    corner[i] = center + rotation * sign.cwiseProduct(half_extents);
  }
  // Faces by corner bit pattern: -x, +x, -y, +y, -z, +z.
  static constexpr int kFaces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                       {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& f : kFaces) addQuad(corner[f[0]], corner[f[1]], corner[f[2]], corner[f[3]], surface);
}

void TriangleMesh::addCylinder(const Eigen::Vector3d& base, double radius, double height, int segments,
                               Surface surface) {
  const Eigen::Vector3d top = base + Eigen::Vector3d(0, 0, height);
  for (int i = 0; i < segments; ++i) {
    const double a0 = 2.0 * M_PI * i / segments, a1 = 2.0 * M_PI * (i + 1) / segments;
    const Eigen::Vector3d r0(radius * std::cos(a0), radius * std::sin(a0), 0.0);
    const Eigen::Vector3d r1(radius * std::cos(a1), radius * std::sin(a1), 0.0);
    addQuad(base + r0, base + r1, top + r1, top + r0, surface);
    addTriangle(top, top + r0, top + r1, surface);
  }
}

void TriangleMesh::addTetrahedron(const Eigen::Vector3d& center, const Eigen::Matrix3d& rotation, double size,
                                  Surface surface) {
  const double h = 0.5 * size;
  const Eigen::Vector3d p0 = center + rotation * Eigen::Vector3d(h, h, h);
  const Eigen::Vector3d p1 = center + rotation * Eigen::Vector3d(h, -h, -h);
  const Eigen::Vector3d p2 = center + rotation * Eigen::Vector3d(-h, h, -h);
  const Eigen::Vector3d p3 = center + rotation * Eigen::Vector3d(-h, -h, h);
  addTriangle(p0, p1, p2, surface);
  addTriangle(p0, p3, p1, surface);
  addTriangle(p0, p2, p3, surface);
  addTriangle(p1, p3, p2, surface);
}

void TriangleMesh::append(const TriangleMesh& other) {
  const uint32_t offset = static_cast<uint32_t>(vertices_.size());
  vertices_.insert(vertices_.end(), other.vertices_.begin(), other.vertices_.end());
  for (const auto& t : other.triangles_) triangles_.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  surfaces_.insert(surfaces_.end(), other.surfaces_.begin(), other.surfaces_.end());
}

Eigen::Matrix3d yawRotation(double yaw_rad) {
  return Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

}  // namespace lightloc::data::sim
