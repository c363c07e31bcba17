// Embree 3 wrappers: a device and a committed BVH over a TriangleMesh, owned RAII-style, plus the
// batched closest-hit query the scanner uses.
#pragma once

#include "lightloc/sim/triangle_mesh.h"

#include <embree3/rtcore.h>

#include <vector>

namespace lightloc::data::sim {

// One Embree device; `build_threads` bounds the threads Embree uses to build BVHs (0 = all cores).
class EmbreeDevice {
 public:
  explicit EmbreeDevice(int build_threads);
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;

  RTCDevice handle() const { return device_; }
  // Throws lightloc::Error with Embree's message if the last call on this device failed.
  void check(const char* what) const;

 private:
  RTCDevice device_ = nullptr;
};

// A committed scene over a copy of `mesh`'s triangles; keeps the per-triangle surfaces.
class EmbreeScene {
 public:
  EmbreeScene(const EmbreeDevice& device, const TriangleMesh& mesh);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // Intersects `rays` in place (closest hit, tfar shortened, hit.geomID set on a hit).
  void intersect(std::vector<RTCRayHit>& rays) const;
  // The surface of triangle `prim_id`.
  const Surface& surface(unsigned prim_id) const { return surfaces_[prim_id]; }
  bool empty() const { return surfaces_.empty(); }

 private:
  RTCScene scene_ = nullptr;
  std::vector<Surface> surfaces_;
};

}  // namespace lightloc::data::sim
