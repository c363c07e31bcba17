// Arc-length resampling, smoothing and nearest-point queries (nanoflann k-d tree).
#include "lightloc/sim/arc_path.h"

#include "base/error.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace lightloc::data::sim {

namespace {

// Positioning jitter is centimetres over metres; these windows remove it without cutting corners
// (turn radii in cities are >= ~10 m). Altitude is noisier and changes slowly, so it gets more.
constexpr double kSmoothXyM = 2.0;
constexpr double kSmoothZM = 10.0;
constexpr double kTangentBaseM = 2.0;

std::vector<Eigen::Vector3d> boxSmooth(const std::vector<Eigen::Vector3d>& in, int half_xy, int half_z) {
  const int n = static_cast<int>(in.size());
  std::vector<Eigen::Vector3d> out(in.size());
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    double z = 0.0;
    int count_xy = 0, count_z = 0;
    for (int k = std::max(0, i - half_z); k <= std::min(n - 1, i + half_z); ++k) {
      z += in[k].z();
      ++count_z;
      if (std::abs(k - i) <= half_xy) {
        xy += in[k].head<2>();
        ++count_xy;
      }
    }
    out[i] << xy / count_xy, z / count_z;
  }
  return out;
}

}  // namespace

// The nanoflann adaptor over ArcPath::Index's samples. In a named namespace, not an anonymous
// one: a member of ArcPath::Index (declared in the header) may not have a type of internal linkage.
namespace arc_path_detail {
struct Cloud {
  const std::vector<Eigen::Vector3d>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(size_t i, size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 2, size_t>;
}  // namespace arc_path_detail

// Owns its copy of the samples so that copies of an ArcPath can share it safely.
struct ArcPath::Index {
  using Cloud = arc_path_detail::Cloud;
  using Tree = arc_path_detail::Tree;
  std::vector<Eigen::Vector3d> points;
  Cloud cloud;
  Tree tree;
  explicit Index(std::vector<Eigen::Vector3d> samples)
      : points(std::move(samples)), cloud{&points}, tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree.buildIndex();
  }
};

ArcPath::ArcPath(const std::vector<RoutePoint>& points, double step_m) : step_(step_m) {
  // Walk the polyline and emit a sample every step_ of horizontal travel.
  std::vector<Eigen::Vector3d> raw{points.front().position};
  times_.push_back(points.front().time_s);
  double carried = 0.0;  // distance travelled since the last sample
  for (size_t i = 1; i < points.size(); ++i) {
    const Eigen::Vector3d a = points[i - 1].position, b = points[i].position;
    const double segment = (b - a).head<2>().norm();
    if (segment < 1e-9) continue;
    double along = step_ - carried;
    while (along <= segment) {
      const double f = along / segment;
      raw.push_back(a + f * (b - a));
      times_.push_back(points[i - 1].time_s + f * (points[i].time_s - points[i - 1].time_s));
      along += step_;
    }
    carried = segment - (along - step_);
  }
  if (raw.size() < 3) throw InputError("route: moves less than " + std::to_string(2 * step_) + " m");
  positions_ = boxSmooth(raw, static_cast<int>(kSmoothXyM / step_), static_cast<int>(kSmoothZM / step_));
  index_ = std::make_shared<const Index>(positions_);
}

Eigen::Vector3d ArcPath::position(double s) const {
  const double u = std::clamp(s / step_, 0.0, static_cast<double>(positions_.size() - 1));
  const size_t i = std::min(static_cast<size_t>(u), positions_.size() - 2);
  const double f = u - static_cast<double>(i);
  return (1.0 - f) * positions_[i] + f * positions_[i + 1];
}

Eigen::Vector3d ArcPath::tangent(double s) const {
  const double lo = std::clamp(s - kTangentBaseM, 0.0, length() - 2 * kTangentBaseM);
  return (position(lo + 2 * kTangentBaseM) - position(lo)).normalized();
}

Eigen::Vector3d ArcPath::left(double s) const {
  const Eigen::Vector3d t = tangent(s);
  return Eigen::Vector3d(-t.y(), t.x(), 0.0).normalized();
}

double ArcPath::time(double s) const {
  const double u = std::clamp(s / step_, 0.0, static_cast<double>(times_.size() - 1));
  const size_t i = std::min(static_cast<size_t>(u), times_.size() - 2);
  const double f = u - static_cast<double>(i);
  return (1.0 - f) * times_[i] + f * times_[i + 1];
}

PathProjection ArcPath::project(const Eigen::Vector2d& xy) const {
  size_t nearest = 0;
  double squared = 0.0;
  index_->tree.knnSearch(xy.data(), 1, &nearest, &squared);
  return refine(xy, nearest);
}

std::vector<PathProjection> ArcPath::projectAll(const Eigen::Vector2d& xy, double radius_m) const {
  std::vector<std::pair<size_t, double>> hits;
  index_->tree.radiusSearch(xy.data(), radius_m * radius_m, hits, nanoflann::SearchParams(32, 0.0f, false));
  std::sort(hits.begin(), hits.end());
  // A pass shows as a local minimum of the distance along the path; a neighbour outside the
  // radius counts as farther.
  std::vector<PathProjection> passes;
  constexpr double kOutside = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < hits.size(); ++k) {
    const size_t i = hits[k].first;
    const double before = k > 0 && hits[k - 1].first + 1 == i ? hits[k - 1].second : kOutside;
    const double after = k + 1 < hits.size() && hits[k + 1].first == i + 1 ? hits[k + 1].second : kOutside;
    if (hits[k].second > before || hits[k].second >= after) continue;
    const PathProjection p = refine(xy, i);
    if (p.distance <= radius_m) passes.push_back(p);
  }
  return passes;
}

PathProjection ArcPath::refine(const Eigen::Vector2d& xy, size_t nearest) const {
  // Refine on the two segments around the nearest sample.
  PathProjection best;
  best.distance = std::numeric_limits<double>::infinity();
  for (size_t i = nearest > 0 ? nearest - 1 : 0; i + 1 < positions_.size() && i <= nearest; ++i) {
    const Eigen::Vector2d a = positions_[i].head<2>(), b = positions_[i + 1].head<2>();
    const Eigen::Vector2d ab = b - a;
    const double f = std::clamp((xy - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const Eigen::Vector2d closest = a + f * ab;
    const double d = (xy - closest).norm();
    if (d < best.distance) {
      best.distance = d;
      best.s = (static_cast<double>(i) + f) * step_;
      const Eigen::Vector2d r = xy - closest;
      best.lateral = (ab.x() * r.y() - ab.y() * r.x()) >= 0.0 ? d : -d;
    }
  }
  return best;
}

}  // namespace lightloc::data::sim
