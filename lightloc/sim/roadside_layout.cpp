// Object placement: each side of the street is walked along the reference route; spacings are
// drawn around the configured densities, and anything whose footprint would reach into the street
// (inside a bend, where the offset lines fold) is left out.
#include "lightloc/sim/roadside_layout.h"

#include "lightloc/sim/counter_rng.h"

#include <algorithm>
#include <cmath>

namespace lightloc::data::sim {

namespace {

constexpr double kClearanceToleranceM = 0.5;

// Object kinds keep independent random streams, so adding signs never moves the buildings.
enum class Kind : uint64_t { kBuilding = 1, kPole, kSign, kTree, kSlot };

double headingAt(const StreetLayout& layout, double s) {
  const Eigen::Vector3d t = layout.reference().tangent(s);
  return std::atan2(t.y(), t.x());
}

// True when `xy` is at least `d` (less a tolerance) from the road centre line.
bool clear(const StreetLayout& layout, const Eigen::Vector2d& xy, double d) {
  return layout.distanceFromCentre(xy) >= d - kClearanceToleranceM;
}

Eigen::Vector3d onGround(const StreetLayout& layout, Eigen::Vector3d p) {
  p.z() = layout.groundHeight(p.head<2>());
  return p;
}

class Planner {
 public:
  Planner(const StreetLayout& layout, const DensityConfig& density, double s_begin, double s_end, uint64_t seed)
      : layout_(layout), density_(density), s_begin_(s_begin), s_end_(s_end), seed_(seed) {}

  void side(Side side, RoadsideLayout& out) const {
    const uint64_t side_key = side == Side::kLeft ? 1 : 2;
    buildings(side, side_key, out);
    poles(side, side_key, out);
    signs(side, side_key, out);
    trees(side, side_key, out);
    slots(side, side_key, out);
  }

 private:
  CounterRng rng(Kind kind, uint64_t side_key, uint64_t index) const {
    return CounterRng(seed_, RngStream::kLayout, {static_cast<uint64_t>(kind), side_key, index});
  }
  // Yaw of the outward direction (away from the road) on `side` at `s`.
  double outwardYaw(Side side, double s) const {
    return headingAt(layout_, s) + (side == Side::kLeft ? M_PI_2 : -M_PI_2);
  }

  void buildings(Side side, uint64_t side_key, RoadsideLayout& out) const {
    if (density_.buildings_per_100m <= 0.0) return;
    const double spacing = 100.0 / density_.buildings_per_100m;
    double s = s_begin_;
    for (uint64_t i = 0; s < s_end_; ++i) {
      const CounterRng r = rng(Kind::kBuilding, side_key, i);
      const double width = spacing * r.uniform(0, 0.55, 0.95);
      const double mid = s + 0.5 * width;
      s += spacing;
      if (r.chance(1, 0.1) || mid + 0.5 * width > s_end_) continue;  // an empty lot
      BuildingSpec b;
      b.width = width;
      b.depth = r.uniform(2, 8.0, 18.0);
      b.floor_height = r.uniform(3, 2.9, 3.6);
      // Mostly low-rise with a tail of towers, as along an arterial road.
      const int floors = 1 + static_cast<int>(std::floor(std::pow(r.unit(4), 2.0) * 9.0));
      b.height = floors * b.floor_height + r.uniform(5, 0.3, 1.2);
      b.bay_width = r.uniform(6, 2.8, 4.5);
      b.reflectivity = static_cast<float>(r.uniform(7, 0.2, 0.6));
      const double front_d = layout_.buildingLine() + r.uniform(8, 0.0, 3.0);
      // Local x runs along the street so that local y (x turned left) points away from the road.
      b.yaw = outwardYaw(side, mid) - M_PI_2;
      b.front_centre = layout_.at(mid, layout_.lateralOf(side, front_d), 0.0);
      const Eigen::Vector2d along(std::cos(b.yaw), std::sin(b.yaw));
      const Eigen::Vector2d outward(-along.y(), along.x());
      const Eigen::Vector2d c = b.front_centre.head<2>();
      bool fits = true;
      for (double u : {-0.5, 0.0, 0.5}) {
        for (double v : {0.0, 1.0})
          fits = fits && clear(layout_, c + u * b.width * along + v * b.depth * outward, layout_.buildingLine());
      }
      if (!fits) continue;
      b.front_centre.z() = layout_.sidewalkHeight(mid) - 0.3;  // sunk a little: no gap under uneven ground
      out.buildings.push_back(b);
    }
  }

  void poles(Side side, uint64_t side_key, RoadsideLayout& out) const {
    if (density_.poles_per_100m <= 0.0) return;
    const double spacing = 100.0 / density_.poles_per_100m;
    const double d = layout_.curbEdge() + 0.5;
    for (uint64_t i = 0;; ++i) {
      const CounterRng r = rng(Kind::kPole, side_key, i);
      const double s = s_begin_ + (i + r.uniform(0, 0.3, 0.7)) * spacing;
      if (s > s_end_) break;
      const Eigen::Vector3d base = onGround(layout_, layout_.at(s, layout_.lateralOf(side, d), 0.0));
      if (!clear(layout_, base.head<2>(), d)) continue;
      PoleSpec p;
      p.base = base;
      p.height = r.uniform(1, 6.5, 9.5);
      p.arm_yaw = outwardYaw(side, s) + M_PI;
      p.arm_length = r.uniform(2, 1.2, 2.8);
      out.poles.push_back(p);
    }
  }

  void signs(Side side, uint64_t side_key, RoadsideLayout& out) const {
    if (density_.signs_per_100m <= 0.0) return;
    const double spacing = 100.0 / density_.signs_per_100m;
    const double d = layout_.curbEdge() + 0.35;
    for (uint64_t i = 0;; ++i) {
      const CounterRng r = rng(Kind::kSign, side_key, i);
      const double s = s_begin_ + (i + r.uniform(0, 0.1, 0.9)) * spacing;
      if (s > s_end_) break;
      const Eigen::Vector3d base = onGround(layout_, layout_.at(s, layout_.lateralOf(side, d), 0.0));
      if (!clear(layout_, base.head<2>(), d)) continue;
      SignSpec g;
      g.base = base;
      // Traffic on the right drives along the route; the plate faces the cars coming at it.
      g.facing_yaw = headingAt(layout_, s) + (side == Side::kRight ? M_PI : 0.0);
      g.post_height = r.uniform(1, 1.9, 2.6);
      g.plate_size = r.uniform(2, 0.5, 0.9);
      g.diamond = r.chance(3, 0.3);
      out.signs.push_back(g);
    }
  }

  void trees(Side side, uint64_t side_key, RoadsideLayout& out) const {
    if (density_.trees_per_100m <= 0.0) return;
    const double spacing = 100.0 / density_.trees_per_100m;
    for (uint64_t i = 0;; ++i) {
      const CounterRng r = rng(Kind::kTree, side_key, i);
      const double s = s_begin_ + (i + r.uniform(0, 0.2, 0.8)) * spacing;
      if (s > s_end_) break;
      if (r.chance(1, 0.15)) continue;  // a gap in the row
      const double d = layout_.sidewalkEdge() - r.uniform(2, 0.6, 1.0);
      const Eigen::Vector3d base = onGround(layout_, layout_.at(s, layout_.lateralOf(side, d), 0.0));
      if (!clear(layout_, base.head<2>(), d)) continue;
      TreeSpec t;
      t.id = side_key << 32 | i;
      t.base = base;
      t.trunk_radius = r.uniform(3, 0.12, 0.3);
      t.trunk_height = r.uniform(4, 2.2, 4.0);
      const double radius = r.uniform(5, 1.8, 3.8);
      t.canopy_radii = Eigen::Vector3d(radius, radius, radius * r.uniform(6, 0.6, 1.0));
      out.trees.push_back(t);
    }
  }

  void slots(Side side, uint64_t side_key, RoadsideLayout& out) const {
    if (layout_.config().parking_width_m < 2.0) return;
    const double d = layout_.lanesEdge() + 0.5 * layout_.config().parking_width_m;
    const double length = 6.5;
    for (uint64_t i = 0;; ++i) {
      const double s = s_begin_ + (i + 0.5) * length;
      if (s > s_end_) break;
      const Eigen::Vector2d xy = layout_.at(s, layout_.lateralOf(side, d), 0.0).head<2>();
      if (std::abs(layout_.distanceFromCentre(xy) - d) > kClearanceToleranceM) continue;
      out.slots.push_back({side_key << 32 | i, s, side, length});
    }
  }

  const StreetLayout& layout_;
  const DensityConfig& density_;
  double s_begin_, s_end_;
  uint64_t seed_;
};

}  // namespace

RoadsideLayout planRoadside(const StreetLayout& layout, const DensityConfig& density, double s_begin, double s_end,
                            uint64_t seed) {
  RoadsideLayout out;
  const Planner planner(layout, density, s_begin, s_end, seed);
  planner.side(Side::kLeft, out);
  planner.side(Side::kRight, out);
  return out;
}

}  // namespace lightloc::data::sim
