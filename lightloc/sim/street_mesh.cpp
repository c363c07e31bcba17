// Street surfaces are swept along the reference route in 1 m steps. On the inside of a bend the
// offset curves fold back over themselves; curb and sidewalk pieces whose corners fall closer to
// the centre line than they should are left out there (the road, flat and low, may overlap itself).
#include "lightloc/sim/street_mesh.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace lightloc::data::sim {

namespace {

constexpr double kStepM = 1.0;
constexpr double kTerrainCellM = 1.0;
constexpr double kFoldToleranceM = 0.3;
constexpr double kHiddenDepthM = 0.05;  // terrain under the street stays this far below it
constexpr double kMarkingWidthM = 0.15;
constexpr double kMarkingLiftM = 0.01;  // painted lines sit just above the asphalt
constexpr double kDashM = 3.0, kDashPeriodM = 9.0;

const Surface kAsphalt{SurfaceKind::kRoad, 0.12f};
const Surface kPaint{SurfaceKind::kLaneMarking, 0.6f};
const Surface kCurbStone{SurfaceKind::kCurb, 0.35f};
const Surface kPaving{SurfaceKind::kSidewalk, 0.3f};
const Surface kGrass{SurfaceKind::kTerrain, 0.25f};

struct Sweep {
  const StreetLayout& layout;
  TriangleMesh& mesh;

  double roadZ(double d) const { return -kRoadCamber * d; }  // relative to roadHeight(s)

  // A point `d` out from the road centre on `side` at `s`, `dz` above the road centre height.
  Eigen::Vector3d point(double s, Side side, double d, double dz) const {
    return layout.at(s, layout.lateralOf(side, d), dz);
  }
  bool folded(double s, Side side, double d) const {
    return layout.distanceFromCentre(point(s, side, d, 0.0).head<2>()) < d - kFoldToleranceM;
  }

  // A band from d0 to d1 at height z(d) between stations a and b.
  void band(double a, double b, Side side, double d0, double d1, double z0, double z1, Surface surface) const {
    mesh.addQuad(point(a, side, d0, z0), point(a, side, d1, z1), point(b, side, d1, z1), point(b, side, d0, z0),
                 surface);
  }

  void marking(double a, double b, Side side, double d) const {
    const double d0 = std::max(0.0, d - 0.5 * kMarkingWidthM), d1 = d + 0.5 * kMarkingWidthM;
    band(a, b, side, d0, d1, roadZ(d0) + kMarkingLiftM, roadZ(d1) + kMarkingLiftM, kPaint);
  }

  void segment(double a, double b, Side side) const {
    const StreetConfig& c = layout.config();
    const double curb = layout.curbEdge(), walk = layout.sidewalkEdge();
    const double walk_z = layout.sidewalkHeight(a) - layout.roadHeight(a);
    band(a, b, side, 0.0, curb, roadZ(0.0), roadZ(curb), kAsphalt);
    marking(a, b, side, 0.15);  // one line of the double centre line
    marking(a, b, side, layout.lanesEdge());
    const bool dash_on = std::fmod(a, kDashPeriodM) < kDashM;
    for (int lane = 1; lane < c.lanes_per_side && dash_on; ++lane) marking(a, b, side, lane * c.lane_width_m);
    if (folded(a, side, walk) || folded(b, side, walk)) return;
    mesh.addQuad(point(a, side, curb, roadZ(curb)), point(b, side, curb, roadZ(curb)), point(b, side, curb, walk_z),
                 point(a, side, curb, walk_z), kCurbStone);
    band(a, b, side, curb, walk, walk_z, walk_z, kPaving);
  }
};

// Terrain: a height grid over the corridor outside the sidewalks; vertices under the street are
// pushed below it so that the sidewalk's outer edge meets the ground without a gap.
void buildTerrain(const StreetLayout& layout, double s_begin, double s_end, TriangleMesh& mesh) {
  const ArcPath& path = layout.reference();
  const double reach = layout.config().corridor_half_width_m;
  Eigen::Vector2d lo = path.position(s_begin).head<2>(), hi = lo;
  for (double s = s_begin; s <= s_end; s += kStepM) {
    lo = lo.cwiseMin(path.position(s).head<2>());
    hi = hi.cwiseMax(path.position(s).head<2>());
  }
  lo -= Eigen::Vector2d::Constant(reach + kTerrainCellM);
  hi += Eigen::Vector2d::Constant(reach + kTerrainCellM);
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / kTerrainCellM)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / kTerrainCellM)) + 1;
  std::vector<float> height(static_cast<size_t>(nx) * ny);
  std::vector<uint8_t> inside(height.size());
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector2d xy = lo + kTerrainCellM * Eigen::Vector2d(i, j);
      const PathProjection p = path.project(xy);
      const double d = layout.distanceFromCentre(xy);
      const size_t k = static_cast<size_t>(j) * nx + i;
      inside[k] = d <= reach && p.s > s_begin && p.s < s_end;
      const double walk = layout.sidewalkHeight(p.s);
      if (d >= layout.sidewalkEdge()) {
        height[k] = static_cast<float>(walk + layout.terrainRelief(xy, d));
      } else if (d >= layout.curbEdge()) {
        height[k] = static_cast<float>(walk - kHiddenDepthM);
      } else {
        height[k] = static_cast<float>(layout.roadHeight(p.s) - kRoadCamber * d - kHiddenDepthM);
      }
    }
  }
  auto vertex = [&](int i, int j) {
    const Eigen::Vector2d xy = lo + kTerrainCellM * Eigen::Vector2d(i, j);
    return Eigen::Vector3d(xy.x(), xy.y(), height[static_cast<size_t>(j) * nx + i]);
  };
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const size_t k = static_cast<size_t>(j) * nx + i;
      // Cells wholly under the street are skipped: they could never be seen.
      const bool any_inside = inside[k] || inside[k + 1] || inside[k + nx] || inside[k + nx + 1];
      const Eigen::Vector2d centre = lo + kTerrainCellM * Eigen::Vector2d(i + 0.5, j + 0.5);
      if (!any_inside || layout.distanceFromCentre(centre) < layout.sidewalkEdge() - kTerrainCellM) continue;
      mesh.addQuad(vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1), vertex(i, j + 1), kGrass);
    }
  }
}

}  // namespace

void buildStreetMesh(const StreetLayout& layout, double s_begin, double s_end, TriangleMesh& mesh) {
  const Sweep sweep{layout, mesh};
  for (double a = s_begin; a < s_end; a += kStepM) {
    const double b = std::min(a + kStepM, s_end);
    sweep.segment(a, b, Side::kLeft);
    sweep.segment(a, b, Side::kRight);
  }
  buildTerrain(layout, s_begin, s_end, mesh);
}

}  // namespace lightloc::data::sim
