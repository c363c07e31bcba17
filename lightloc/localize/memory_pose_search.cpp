// A scene-memory model's pose search: classes by probability, poses by map overlap (see the header).
#include "lightloc/localize/memory_pose_search.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>

namespace lightloc::localize {

void validateMemoryPoseOptions(const MemoryPoseOptions& options) {
  if (options.classes == 0) throw InputError("memory search: the classes searched first must be at least 1");
  if (!(options.fallback_overlap >= 0.0 && options.fallback_overlap <= 1.0)) {
    throw InputError("memory search: the fallback overlap must be a share in [0, 1]");
  }
  if (!(options.map_radius_m >= 0.0) || !std::isfinite(options.map_radius_m)) {
    throw InputError("memory search: the map radius must be 0 (off) or a positive number of metres");
  }
}

MemoryPoseSearch::MemoryPoseSearch(rt::Context& context, const model::SceneMemory& memory,
                                   const MemoryPoseOptions& options)
    : memory_(memory), options_(options) {
  validateMemoryPoseOptions(options_);
  const bool device = options_.place == MemorySearchPlace::kDevice ||
                      (options_.place == MemorySearchPlace::kAuto && !context.isLavapipe());
  if (device) device_ = std::make_unique<model::MemorySearch>(context, memory_);
  if (options_.map_radius_m > 0) map_ = std::make_unique<PointMap>(memory_.coordinates(), options_.map_radius_m);
}

MemoryPoseSearch::~MemoryPoseSearch() = default;

void MemoryPoseSearch::searchRound(rt::Stream& stream, const std::vector<float>& descriptors,
                                   const Eigen::Matrix3Xd& source, const std::vector<uint32_t>& classes,
                                   const SolverConfig& solver, MemoryPose& best) const {
  const uint64_t rows = static_cast<uint64_t>(source.cols());
  model::MemoryMatches matches;
  if (device_) matches = device_->match(stream, descriptors, rows, classes);
  Eigen::Matrix3Xd target(3, source.cols());
  for (const uint32_t c : classes) {
    // An empty class has nothing to match (the host lookup would search every row for it).
    if (memory_.classOffset(c + 1) == memory_.classOffset(c)) continue;
    const std::vector<float> coordinates =
        device_ ? model::matchedCoordinates(memory_, matches, c) : memory_.lookup(descriptors, rows, c);
    for (Eigen::Index r = 0; r < source.cols(); ++r)
      for (int k = 0; k < 3; ++k) target(k, r) = coordinates[3 * static_cast<uint64_t>(r) + static_cast<uint64_t>(k)];
    ++best.classes_searched;
    const PoseEstimate candidate = solvePose(source, target, solver);
    if (!candidate.ok) {
      if (!best.estimate.ok) best.estimate.failure = candidate.failure;
      continue;
    }
    // By map overlap, or without a map by inliers: a wrong class's matches agree on no pose, so
    // its inlier count stays at chance, but the chance maximum over many classes nears a true
    // pose's count; the overlap of a wrong place's pose does not.
    const double overlap = map_ ? map_->overlap(source, candidate.pose) : -1.0;
    for (const Eigen::Isometry3d& alternative : candidate.alternatives) {
      best.runners_up.push_back({alternative, c, map_ ? map_->overlap(source, alternative) : -1.0});
    }
    const bool better = !best.estimate.ok || overlap > best.map_overlap ||
                        (overlap == best.map_overlap && candidate.inliers > best.estimate.inliers);
    if (better) {
      if (best.estimate.ok) best.runners_up.push_back({best.estimate.pose, best.searched_class, best.map_overlap});
      best.estimate = candidate;
      best.map_overlap = overlap;
      best.searched_class = c;
    } else {
      best.runners_up.push_back({candidate.pose, c, overlap});
    }
  }
}

MemoryPose MemoryPoseSearch::solve(rt::Stream& stream, const std::vector<float>& descriptors,
                                   const Eigen::Matrix3Xd& source, const std::vector<float>& probabilities,
                                   const SolverConfig& solver) const {
  if (probabilities.size() != memory_.classes()) {
    throw Error("memory search: " + std::to_string(probabilities.size()) + " class probabilities for a memory of " +
                std::to_string(memory_.classes()) + " classes");
  }
  // Every class, most probable first (ties: the lower class).
  std::vector<uint32_t> order(probabilities.size());
  for (uint32_t c = 0; c < order.size(); ++c) order[c] = c;
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return probabilities[a] > probabilities[b]; });
  const std::size_t first = std::min<std::size_t>(order.size(), options_.classes);

  MemoryPose best;
  best.estimate.failure = "no class's memory gave a pose";
  searchRound(stream, descriptors, source, {order.begin(), order.begin() + static_cast<std::ptrdiff_t>(first)}, solver,
              best);
  const bool unsure = !best.estimate.ok || best.map_overlap < options_.fallback_overlap;
  if (map_ && options_.fallback_overlap > 0 && unsure && first < order.size()) {
    searchRound(stream, descriptors, source, {order.begin() + static_cast<std::ptrdiff_t>(first), order.end()}, solver,
                best);
  }
  std::stable_sort(best.runners_up.begin(), best.runners_up.end(),
                   [](const PoseCandidate& a, const PoseCandidate& b) { return a.map_overlap > b.map_overlap; });
  return best;
}

}  // namespace lightloc::localize
