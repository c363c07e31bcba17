// Grid-hashed point map and the overlap score of a pose (see the header).
#include "lightloc/localize/point_map.h"

#include "base/error.h"

#include <cmath>

namespace lightloc::localize {

namespace {

// 21 bits per axis (two's complement): +-1e6 cells, +-1,000 km at 1 m cells.
uint64_t cellKey(int64_t x, int64_t y, int64_t z) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  return (uint64_t(x) & kMask) | ((uint64_t(y) & kMask) << 21) | ((uint64_t(z) & kMask) << 42);
}

}  // namespace

PointMap::PointMap(const Eigen::Matrix3Xf& points, double radius) : points_(points), radius_(radius) {
  if (!(radius > 0.0) || !std::isfinite(radius)) throw InputError("point map: the radius must be positive and finite");
  if (!points.allFinite()) throw InputError("point map: a map point is not finite");
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d c = (points.col(i).cast<double>() / radius).array().floor();
    cells_[cellKey(int64_t(c.x()), int64_t(c.y()), int64_t(c.z()))].push_back(static_cast<uint32_t>(i));
  }
}

bool PointMap::hasPointNear(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d c = (p / radius_).array().floor();
  const double r2 = radius_ * radius_;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find(cellKey(int64_t(c.x()) + dx, int64_t(c.y()) + dy, int64_t(c.z()) + dz));
        if (it == cells_.end()) continue;
        for (const uint32_t i : it->second) {
          if ((points_.col(i).cast<double>() - p).squaredNorm() <= r2) return true;
        }
      }
  return false;
}

double PointMap::overlap(const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& pose) const {
  if (points.cols() == 0 || cells_.empty()) return 0.0;
  std::size_t near = 0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d p = pose * Eigen::Vector3d(points.col(i));
    if (p.allFinite() && std::abs(p.x()) < 1e9 && std::abs(p.y()) < 1e9 && std::abs(p.z()) < 1e9 && hasPointNear(p))
      ++near;
  }
  return double(near) / double(points.cols());
}

}  // namespace lightloc::localize
