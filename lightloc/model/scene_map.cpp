// The scene's surface map, its builder and its model-file form (see the header).
#include "lightloc/model/scene_map.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace lightloc::model {

namespace {

constexpr int64_t kCellRange = int64_t{1} << 20;  // 21 bits per axis, two's complement

void checkVoxel(double voxel_m, const std::string& what) {
  if (!(voxel_m > 0.0) || !std::isfinite(voxel_m)) {
    throw InputError(what + ": the map cell size must be a positive number of metres");
  }
}

}  // namespace

SceneMap::SceneMap(Eigen::Matrix3Xf points, double voxel_m) : points_(std::move(points)), voxel_m_(voxel_m) {
  checkVoxel(voxel_m, "scene map");
  if (!points_.allFinite()) throw InputError("scene map: a map point is not finite");
}

void SceneMap::appendTo(ops::TensorFile& file) const {
  if (empty()) return;
  file.tensors.push_back(ops::makeNamedTensor("map.points", {size(), 3},
                                              std::vector<float>(points_.data(), points_.data() + points_.size())));
  file.metadata["map"] = {{"points", size()}, {"voxel_m", voxel_m_}};
}

SceneMap SceneMap::read(const ops::TensorFile& file, const std::string& source) {
  const bool has_tensor = std::any_of(file.tensors.begin(), file.tensors.end(),
                                      [](const ops::NamedTensor& t) { return t.name == "map.points"; });
  if (!file.metadata.contains("map")) {
    if (has_tensor) throw InputError(source + ": tensor 'map.points' without the metadata field 'map'");
    return {};
  }
  const nlohmann::json& meta = file.metadata["map"];
  uint64_t points = 0;
  double voxel = 0.0;
  try {
    points = meta.at("points").get<uint64_t>();
    voxel = meta.at("voxel_m").get<double>();
  } catch (const std::exception&) {
    throw InputError(source + ": field 'map' needs 'points' (a whole number) and 'voxel_m' (metres)");
  }
  if (!(voxel > 0.0) || !std::isfinite(voxel)) throw InputError(source + ": field 'map.voxel_m' must be positive");
  const ops::NamedTensor& t = file.get("map.points", source);
  if (t.shape != std::vector<uint64_t>{points, 3} || t.dtype != ops::DType::F32) {
    throw InputError(source + ": tensor 'map.points' must be " + std::to_string(points) +
                     " x 3 floats (field 'map.points')");
  }
  const std::vector<float> values = t.floats();
  Eigen::Matrix3Xf p = Eigen::Map<const Eigen::Matrix3Xf>(values.data(), 3, static_cast<Eigen::Index>(points));
  if (!p.allFinite()) throw InputError(source + ": tensor 'map.points' holds a non-finite value");
  return SceneMap(std::move(p), voxel);
}

SceneMapBuilder::SceneMapBuilder(double voxel_m) : voxel_m_(voxel_m) { checkVoxel(voxel_m, "scene map builder"); }

void SceneMapBuilder::add(const Eigen::Matrix3Xd& points) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d p = points.col(i);
    if (!p.allFinite()) {
      ++skipped_;
      continue;
    }
    const Eigen::Vector3d c = (p / voxel_m_).array().floor();
    if ((c.array().abs() >= double(kCellRange)).any()) {
      ++skipped_;
      continue;
    }
    const uint64_t key = (uint64_t(int64_t(c.x())) & kMask) | ((uint64_t(int64_t(c.y())) & kMask) << 21) |
                         ((uint64_t(int64_t(c.z())) & kMask) << 42);
    Cell& cell = cells_[key];
    cell.sum += p;
    ++cell.count;
  }
}

SceneMap SceneMapBuilder::finish() const {
  std::vector<std::pair<uint64_t, const Cell*>> sorted;
  sorted.reserve(cells_.size());
  for (const auto& [key, cell] : cells_) sorted.emplace_back(key, &cell);
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  Eigen::Matrix3Xf points(3, static_cast<Eigen::Index>(sorted.size()));
  for (size_t i = 0; i < sorted.size(); ++i) {
    points.col(static_cast<Eigen::Index>(i)) = (sorted[i].second->sum / double(sorted[i].second->count)).cast<float>();
  }
  return SceneMap(std::move(points), voxel_m_);
}

}  // namespace lightloc::model
