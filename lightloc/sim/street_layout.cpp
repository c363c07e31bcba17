// Cross-section geometry and ground heights.
#include "lightloc/sim/street_layout.h"

#include "lightloc/sim/counter_rng.h"

#include <algorithm>
#include <cmath>

namespace lightloc::data::sim {

namespace {

// The terrain rises from the sidewalk level to its full relief over this distance, so that the
// ground meets the sidewalk without a step.
constexpr double kReliefRampM = 8.0;

double smoothstep(double t) { return t * t * (3.0 - 2.0 * t); }

}  // namespace

StreetLayout::StreetLayout(ArcPath reference, double route_height_m, const StreetConfig& street, uint64_t seed)
    : reference_(std::move(reference)),
      route_height_m_(route_height_m),
      street_(street),
      seed_(seed),
      centre_offset_((street.ego_lane + 0.5) * street.lane_width_m) {}

double StreetLayout::roadHeight(double s) const { return reference_.position(s).z() - route_height_m_; }

double StreetLayout::sidewalkHeight(double s) const {
  return roadHeight(s) - kRoadCamber * curbEdge() + street_.curb_height_m;
}

Eigen::Vector3d StreetLayout::at(double s, double lateral, double z) const {
  Eigen::Vector3d p = reference_.position(s) + lateral * reference_.left(s);
  p.z() = roadHeight(s) + z;
  return p;
}

double StreetLayout::distanceFromCentre(const Eigen::Vector2d& xy) const {
  const PathProjection p = reference_.project(xy);
  return std::abs(p.lateral - centre_offset_);
}

double StreetLayout::valueNoise(const Eigen::Vector2d& xy, double cell_m, uint64_t octave) const {
  const double gx = xy.x() / cell_m, gy = xy.y() / cell_m;
  const double fx = std::floor(gx), fy = std::floor(gy);
  const auto ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  auto lattice = [&](int64_t x, int64_t y) {
    return 2.0 * toUnit(randomBits(seed_, RngStream::kTerrain,
                                   {octave, static_cast<uint64_t>(x), static_cast<uint64_t>(y)})) -
           1.0;
  };
  const double tx = smoothstep(gx - fx), ty = smoothstep(gy - fy);
  const double bottom = lattice(ix, iy) + tx * (lattice(ix + 1, iy) - lattice(ix, iy));
  const double top = lattice(ix, iy + 1) + tx * (lattice(ix + 1, iy + 1) - lattice(ix, iy + 1));
  return bottom + ty * (top - bottom);
}

double StreetLayout::terrainRelief(const Eigen::Vector2d& xy, double distance_from_centre) const {
  const double ramp = std::clamp((distance_from_centre - sidewalkEdge()) / kReliefRampM, 0.0, 1.0);
  const double noise = 0.7 * valueNoise(xy, 12.0, 0) + 0.3 * valueNoise(xy, 3.0, 1);
  return smoothstep(ramp) * street_.ground_roughness_m * noise;
}

double StreetLayout::groundHeight(const Eigen::Vector2d& xy, const PathProjection& p) const {
  const double d = std::abs(p.lateral - centre_offset_);
  if (d < curbEdge()) return roadHeight(p.s) - kRoadCamber * d;
  return sidewalkHeight(p.s) + terrainRelief(xy, d);
}

}  // namespace lightloc::data::sim
