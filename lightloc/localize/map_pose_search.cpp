// Correlative pose search against the scene map (see the header).
#include "lightloc/localize/map_pose_search.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <unordered_map>

namespace lightloc::localize {

namespace {

// Scan points farther than this horizontally are not scored: at 5 deg of heading error a point
// 40 m out lands 3.5 m away, so far points only blur the score; ICP uses them all afterwards.
constexpr double kScoreRange = 40.0;
// Candidates come only from hypotheses within this height of the first (the solver's own): a
// hypothesis far above or below the scan's ground is not a place to search around.
constexpr double kHeightWindow = 3.0;
// Scored points above or below the sensor by more than this are dropped (tall facades add little).
constexpr double kScoreHeight = 20.0;

double yawOf(const Eigen::Matrix3d& r) { return std::atan2(r(1, 0), r(0, 0)); }

// Cells per axis of the occupancy grid for the worst case the options allow.
void gridShape(const MapSearchOptions& o, double& horizontal, double& vertical) {
  horizontal = (2.0 * (o.radius_m + kScoreRange)) / o.cell_m + 4.0;
  vertical = (2.0 * (kHeightWindow + kScoreHeight)) / o.cell_m + 4.0;
}

}  // namespace

void validateMapSearchOptions(const MapSearchOptions& o) {
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(o.radius_m)) throw InputError("map pose search: radius_m must be a positive number of metres");
  if (!positive(o.step_m)) throw InputError("map pose search: step_m must be a positive number of metres");
  if (!positive(o.yaw_step_deg) || o.yaw_step_deg > 180.0) {
    throw InputError("map pose search: yaw_step_deg must be in (0, 180]");
  }
  if (!positive(o.cell_m)) throw InputError("map pose search: cell_m must be a positive number of metres");
  if (o.score_points < 3) throw InputError("map pose search: score_points must be at least 3");
  if (o.refine_top < 1) throw InputError("map pose search: refine_top must be at least 1");
  if (!(o.distinct_m >= 0.0) || !(o.distinct_deg >= 0.0)) {
    throw InputError("map pose search: distinct_m and distinct_deg must not be negative");
  }
  double horizontal = 0, vertical = 0;
  gridShape(o, horizontal, vertical);
  const double cells = horizontal * horizontal * vertical;
  if (cells > double(o.max_cells)) {
    throw InputError("map pose search: radius_m " + std::to_string(o.radius_m) + " at cell_m " +
                     std::to_string(o.cell_m) + " needs an occupancy grid of " + std::to_string(uint64_t(cells)) +
                     " cells, more than max_cells " + std::to_string(o.max_cells));
  }
  const double positions = M_PI * (o.radius_m / o.step_m) * (o.radius_m / o.step_m);
  if (positions * (360.0 / o.yaw_step_deg) > 1e8) {
    throw InputError(
        "map pose search: radius_m / step_m and yaw_step_deg give more than 1e8 candidates per hypothesis");
  }
}

MapPoseSearch::MapPoseSearch(const Eigen::Matrix3Xf& map_points, const PoseRefiner& refiner,
                             const MapSearchOptions& options)
    : map_(map_points), refiner_(refiner), options_(options) {
  validateMapSearchOptions(options_);
  if (!map_.allFinite()) throw InputError("map pose search: a map point is not finite");
}

MapSearchResult MapPoseSearch::search(const Eigen::Matrix3Xd& points,
                                      std::span<const Eigen::Isometry3d> hypotheses) const {
  MapSearchResult out;
  if (hypotheses.empty() || points.cols() < 3 || map_.cols() < 3) return out;
  const Eigen::Isometry3d& first = hypotheses.front();
  out.refined.pose = first;

  // The first hypothesis's tilt (its rotation without the heading) is kept for every candidate:
  // a point's height above the sensor then does not depend on the heading searched.
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(-yawOf(first.rotation()), Eigen::Vector3d::UnitZ()) * first.rotation();
  std::vector<Eigen::Vector3d> levelled;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d q = tilt * Eigen::Vector3d(points.col(i));
    if (q.head<2>().norm() <= kScoreRange && std::abs(q.z()) <= kScoreHeight) levelled.push_back(q);
  }
  if (levelled.size() < 3) return out;
  std::vector<Eigen::Vector3d> scored;
  const std::size_t m = std::min<std::size_t>(levelled.size(), options_.score_points);
  for (std::size_t j = 0; j < m; ++j) scored.push_back(levelled[j * levelled.size() / m]);

  // Candidate positions: grid nodes within radius_m of a hypothesis of the solver's height.
  struct Position {
    double x, y, z;
  };
  std::vector<Position> positions;
  {
    std::unordered_map<uint64_t, std::size_t> seen;
    const double step = options_.step_m;
    const int64_t reach = static_cast<int64_t>(std::ceil(options_.radius_m / step));
    for (const Eigen::Isometry3d& h : hypotheses) {
      const Eigen::Vector3d c = h.translation();
      if (!c.allFinite() || std::abs(c.z() - first.translation().z()) > kHeightWindow) continue;
      const int64_t cx = static_cast<int64_t>(std::llround(c.x() / step));
      const int64_t cy = static_cast<int64_t>(std::llround(c.y() / step));
      for (int64_t dx = -reach; dx <= reach; ++dx)
        for (int64_t dy = -reach; dy <= reach; ++dy) {
          // On the lattice of map cells too (the scoring's shortcut needs it; a no-op when the
          // step is a multiple of the cell).
          const double x = std::round(double(cx + dx) * step / options_.cell_m) * options_.cell_m;
          const double y = std::round(double(cy + dy) * step / options_.cell_m) * options_.cell_m;
          if (std::hypot(x - c.x(), y - c.y()) > options_.radius_m) continue;
          const uint64_t k = (uint64_t(cx + dx) & 0xffffffffu) | (uint64_t(cy + dy) << 32);
          if (seen.emplace(k, positions.size()).second) positions.push_back({x, y, c.z()});
        }
    }
  }
  if (positions.empty()) return out;

  // Occupancy of the map over the region the candidates can reach, each map point marking its cell
  // and the 26 around it (a candidate is up to half a step off the truth).
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (const Position& p : positions) {
    lo[0] = std::min(lo[0], p.x), hi[0] = std::max(hi[0], p.x);
    lo[1] = std::min(lo[1], p.y), hi[1] = std::max(hi[1], p.y);
    lo[2] = std::min(lo[2], p.z), hi[2] = std::max(hi[2], p.z);
  }
  const double cell = options_.cell_m;
  const double margin_xy = kScoreRange + 2 * cell, margin_z = kScoreHeight + 2 * cell;
  // The grid's corner on the absolute lattice of cells, so that a position snapped to that lattice
  // is a whole number of cells from it (the scoring below adds per-point cell offsets).
  for (int k = 0; k < 2; ++k) lo[k] = std::floor((lo[k] - margin_xy) / cell) * cell, hi[k] += margin_xy;
  lo[2] -= margin_z, hi[2] += margin_z;
  const int64_t nx = static_cast<int64_t>(std::ceil((hi[0] - lo[0]) / cell)) + 1;
  const int64_t ny = static_cast<int64_t>(std::ceil((hi[1] - lo[1]) / cell)) + 1;
  const int64_t nz = static_cast<int64_t>(std::ceil((hi[2] - lo[2]) / cell)) + 1;
  const uint64_t cells = uint64_t(nx) * uint64_t(ny) * uint64_t(nz);
  if (cells > options_.max_cells) {
    // Hypotheses spread wider than one search neighbourhood: search around the first one only.
    if (hypotheses.size() > 1) return search(points, hypotheses.first(1));
    throw Error("map pose search: occupancy grid of " + std::to_string(cells) + " cells exceeds max_cells");
  }
  std::vector<uint8_t> occupied(cells, 0);
  auto index = [&](int64_t ix, int64_t iy, int64_t iz) {
    return (uint64_t(iz) * uint64_t(ny) + uint64_t(iy)) * uint64_t(nx) + uint64_t(ix);
  };
  for (Eigen::Index i = 0; i < map_.cols(); ++i) {
    const int64_t ix = static_cast<int64_t>(std::floor((map_(0, i) - lo[0]) / cell));
    const int64_t iy = static_cast<int64_t>(std::floor((map_(1, i) - lo[1]) / cell));
    const int64_t iz = static_cast<int64_t>(std::floor((map_(2, i) - lo[2]) / cell));
    if (ix < 0 || iy < 0 || iz < 0 || ix >= nx || iy >= ny || iz >= nz) continue;
    for (int64_t dz = -1; dz <= 1; ++dz)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dx = -1; dx <= 1; ++dx) {
          const int64_t a = ix + dx, b = iy + dy, c = iz + dz;
          if (a >= 0 && b >= 0 && c >= 0 && a < nx && b < ny && c < nz) occupied[index(a, b, c)] = 1;
        }
  }

  // Score every (position, heading). Positions sit on the cell lattice, so a point's cell is the
  // position's cell plus the point's own offset, computed once per heading: the inner loop is one
  // add and one byte load per point. The margins keep every horizontal offset inside the grid.
  const uint32_t headings = std::max<uint32_t>(1, static_cast<uint32_t>(std::lround(360.0 / options_.yaw_step_deg)));
  const int64_t row = nx, layer_size = nx * ny;
  std::vector<int64_t> offsets(scored.size() * headings);
  for (uint32_t h = 0; h < headings; ++h) {
    const double yaw = 2.0 * M_PI * double(h) / double(headings);
    const double cs = std::cos(yaw), sn = std::sin(yaw);
    for (std::size_t j = 0; j < scored.size(); ++j) {
      const double x = cs * scored[j].x() - sn * scored[j].y(), y = sn * scored[j].x() + cs * scored[j].y();
      offsets[h * scored.size() + j] =
          static_cast<int64_t>(std::floor(x / cell)) + static_cast<int64_t>(std::floor(y / cell)) * row;
    }
  }
  std::vector<float> scores(positions.size() * headings);
  std::vector<int64_t> layer(scored.size());
  for (std::size_t p = 0; p < positions.size(); ++p) {
    const Position& at = positions[p];
    const int64_t cx = std::llround((at.x - lo[0]) / cell), cy = std::llround((at.y - lo[1]) / cell);
    for (std::size_t j = 0; j < scored.size(); ++j) {
      const int64_t iz = static_cast<int64_t>(std::floor((at.z + scored[j].z() - lo[2]) / cell));
      layer[j] = iz >= 0 && iz < nz ? cx + cy * row + iz * layer_size : -1;  // -1: outside the grid
    }
    for (uint32_t h = 0; h < headings; ++h) {
      const int64_t* off = &offsets[h * scored.size()];
      uint32_t hits = 0;
      for (std::size_t j = 0; j < scored.size(); ++j) {
        if (layer[j] >= 0) hits += occupied[static_cast<uint64_t>(layer[j] + off[j])];
      }
      scores[p * headings + h] = float(hits) / float(scored.size());
    }
  }
  out.candidates_scored = scores.size();

  // The best distinct candidates, each refined; the refinement of highest fitness wins.
  std::vector<uint32_t> order(scores.size());
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return scores[a] > scores[b]; });
  out.best_score = scores[order.front()];
  std::vector<std::pair<Eigen::Vector2d, double>> chosen;
  const double distinct_rad = options_.distinct_deg * M_PI / 180.0;
  for (const uint32_t c : order) {
    if (chosen.size() >= options_.refine_top) break;
    const Position& at = positions[c / headings];
    const double yaw = 2.0 * M_PI * double(c % headings) / double(headings);
    const Eigen::Vector2d xy(at.x, at.y);
    bool repeat = false;
    for (const auto& [other_xy, other_yaw] : chosen) {
      const double turn = std::abs(std::remainder(yaw - other_yaw, 2.0 * M_PI));
      if ((xy - other_xy).norm() < options_.distinct_m && turn < distinct_rad) repeat = true;
    }
    if (repeat) continue;
    chosen.emplace_back(xy, yaw);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * tilt;
    pose.translation() = Eigen::Vector3d(at.x, at.y, at.z);
    const RefinedPose refined = refiner_.refine(points, pose);
    ++out.poses_refined;
    if (refined.accepted && (!out.refined.accepted || refined.fitness > out.refined.fitness)) out.refined = refined;
  }
  return out;
}

}  // namespace lightloc::localize
