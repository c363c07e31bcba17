// Moving cars and pedestrians of one drive: each follows the street at its own speed, so the
// same place holds different traffic in every drive and at every time.
#pragma once

#include "lightloc/sim/object_meshes.h"
#include "lightloc/sim/scene_config.h"
#include "lightloc/sim/street_layout.h"
#include "lightloc/sim/triangle_mesh.h"

#include <vector>

namespace lightloc::data::sim {

class Traffic {
 public:
  // Draws the drive's traffic on [s_begin, s_end]; movers wrap around at the ends of the world.
  Traffic(const StreetLayout& layout, const DensityConfig& density, double s_begin, double s_end, uint64_t seed,
          int drive);

  // The movers at `time_s` (seconds since the drive began) within `radius` of `centre`.
  TriangleMesh meshAt(double time_s, const Eigen::Vector3d& centre, double radius) const;
  // Number of moving cars and pedestrians.
  size_t size() const { return movers_.size(); }

 private:
  struct Mover {
    bool is_car = true;
    Side side = Side::kRight;
    double d = 0.0;         // distance out from the road centre
    double s0 = 0.0;        // arc length at time 0
    double velocity = 0.0;  // signed, metres per second of arc length
    CarShape shape;         // cars
    double height = 1.7;    // pedestrians
  };

  const StreetLayout& layout_;
  double s_begin_, s_end_;
  std::vector<Mover> movers_;
};

}  // namespace lightloc::data::sim
