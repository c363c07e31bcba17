// Traffic drives on the right: right-side lanes move along the route, left-side lanes against it.
// The ego lane is kept free so that no car drives through the sensor.
#include "lightloc/sim/traffic.h"

#include "lightloc/sim/counter_rng.h"

#include <cmath>

namespace lightloc::data::sim {

Traffic::Traffic(const StreetLayout& layout, const DensityConfig& density, double s_begin, double s_end, uint64_t seed,
                 int drive)
    : layout_(layout), s_begin_(s_begin), s_end_(s_end) {
  const double length = s_end - s_begin;
  const StreetConfig& street = layout.config();
  const auto cars = static_cast<uint64_t>(std::lround(density.moving_cars_per_km * length / 1000.0));
  const auto walkers = static_cast<uint64_t>(std::lround(density.pedestrians_per_100m * length / 100.0));
  for (uint64_t i = 0; i < cars + walkers; ++i) {
    const CounterRng r(seed, RngStream::kTraffic, {static_cast<uint64_t>(drive), i});
    Mover m;
    m.is_car = i < cars;
    m.side = r.chance(0, 0.5) ? Side::kLeft : Side::kRight;
    m.s0 = r.uniform(1, s_begin, s_end);
    if (m.is_car) {
      int lane = static_cast<int>(r.uniform(2, 0, street.lanes_per_side));
      if (m.side == Side::kRight && lane == street.ego_lane) {
        if (street.lanes_per_side == 1) {
          m.side = Side::kLeft;  // the only same-direction lane is the ego's
        } else {
          lane = (lane + 1) % street.lanes_per_side;
        }
      }
      m.d = (lane + 0.5) * street.lane_width_m;
      m.velocity = (m.side == Side::kRight ? 1.0 : -1.0) * r.uniform(3, 7.0, 14.0);
      m.shape = carShapeFor(r.unit(4), r.unit(5));
    } else {
      m.d = layout.curbEdge() + r.uniform(2, 0.6, std::max(0.7, street.sidewalk_width_m - 0.6));
      // A fifth of the people stand still (waiting, talking); the others walk either way.
      m.velocity = r.chance(3, 0.2) ? 0.0 : (r.chance(4, 0.5) ? 1.0 : -1.0) * r.uniform(5, 0.9, 1.7);
      m.height = r.uniform(6, 1.5, 1.95);
    }
    movers_.push_back(m);
  }
}

TriangleMesh Traffic::meshAt(double time_s, const Eigen::Vector3d& centre, double radius) const {
  TriangleMesh mesh;
  const double length = s_end_ - s_begin_;
  for (const Mover& m : movers_) {
    const double travelled = std::fmod(m.s0 - s_begin_ + m.velocity * time_s, length);
    const double s = s_begin_ + (travelled < 0.0 ? travelled + length : travelled);
    Eigen::Vector3d ground = layout_.at(s, layout_.lateralOf(m.side, m.d), 0.0);
    if ((ground - centre).head<2>().norm() > radius) continue;
    ground.z() = layout_.groundHeight(ground.head<2>());
    const Eigen::Vector3d t = layout_.reference().tangent(s);
    const double yaw = std::atan2(t.y(), t.x()) + (m.velocity < 0.0 ? M_PI : 0.0);
    if (m.is_car) {
      addCar(ground, yaw, m.shape, SurfaceKind::kMovingCar, mesh);
    } else {
      addPedestrian(ground, yaw, m.height, mesh);
    }
  }
  return mesh;
}

}  // namespace lightloc::data::sim
