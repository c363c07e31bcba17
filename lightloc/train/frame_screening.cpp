// Screening of the training frames: one load per frame (the next one read ahead on another thread).
#include "lightloc/train/frame_screening.h"

#include "base/error.h"
#include "lightloc/data/warnings.h"
#include "ops/sparse/hash_table.h"

#include <cmath>
#include <cstdio>
#include <future>

namespace lightloc::train {

namespace {

// Why `cloud` cannot be trained on, or "" when it can. The augmentation rotates about z and shifts
// in x and y, so a point's reach on x or y is at most its xy distance plus the shift.
std::string unusableReason(const data::PointCloud& cloud, const FrameScreeningLimits& limits) {
  if (cloud.points.empty()) {
    return "the scan has no usable point (" + std::to_string(cloud.read()) + " read, " +
           std::to_string(cloud.dropped_nonfinite) + " non-finite and " + std::to_string(cloud.dropped_far) +
           " far ones dropped)";
  }
  double reach = 0.0;
  for (const Eigen::Vector4f& p : cloud.points) {
    reach =
        std::max({reach, std::hypot(double(p.x()), double(p.y())) + limits.augment_shift_m, std::abs(double(p.z()))});
  }
  // Voxel coordinates are floor(x / voxel_size) in [kAxisMin, kAxisMax].
  const double packable_m = double(ops::sparse::kAxisMax) * double(limits.voxel_size);
  if (reach >= packable_m) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "a point reaches %.1f m from the sensor (augmentation included), beyond the voxel grid's packable "
                  "range of %.1f m at voxel size %g m",
                  reach, packable_m, double(limits.voxel_size));
    return text;
  }
  return "";
}

}  // namespace

std::vector<SkippedFrame> screenTrainingFrames(const std::vector<data::Sequence>& sequences,
                                               const FrameScreeningLimits& limits, const std::string& what) {
  if (!(limits.voxel_size > 0.0f)) throw InputError(what + ": voxel size must be positive");
  std::vector<std::pair<uint32_t, uint32_t>> frames;
  for (size_t s = 0; s < sequences.size(); ++s) {
    for (size_t i = 0; i < sequences[s].size(); ++i) frames.emplace_back(uint32_t(s), uint32_t(i));
  }
  // An unreadable scan is an InputError of the loader; it is kept as the reason.
  auto load = [&sequences](std::pair<uint32_t, uint32_t> f) { return sequences[f.first].loadPoints(f.second); };
  std::vector<SkippedFrame> skipped;
  std::future<data::PointCloud> next;
  if (!frames.empty()) next = std::async(std::launch::async, load, frames[0]);
  for (size_t k = 0; k < frames.size(); ++k) {
    std::string reason;
    try {
      const data::PointCloud cloud = next.get();
      if (k + 1 < frames.size()) next = std::async(std::launch::async, load, frames[k + 1]);
      reason = unusableReason(cloud, limits);
    } catch (const InputError& e) {
      if (k + 1 < frames.size()) next = std::async(std::launch::async, load, frames[k + 1]);
      reason = e.what();
    }
    if (reason.empty()) continue;
    const auto [s, i] = frames[k];
    SkippedFrame bad{s, i, sequences[s].name() + " frame " + std::to_string(i), sequences[s].frame(i).file, reason};
    data::warn(what + ": skipping " + bad.frame + " (" + bad.file.string() + "): " + reason);
    skipped.push_back(std::move(bad));
  }
  if (!skipped.empty() && (skipped.size() == frames.size() ||
                           double(skipped.size()) > limits.max_skipped_fraction * double(frames.size()))) {
    std::string first;
    for (size_t k = 0; k < std::min<size_t>(3, skipped.size()); ++k) {
      first += (k ? "; " : "") + skipped[k].frame + " (" + skipped[k].file.string() + "): " + skipped[k].reason;
    }
    char share[32];
    std::snprintf(share, sizeof share, "%.0f %%", 100.0 * limits.max_skipped_fraction);
    throw InputError(
        what + ": " + std::to_string(skipped.size()) + " of " + std::to_string(frames.size()) +
        " training frames cannot be used (" +
        (skipped.size() == frames.size() ? std::string("all of them") : "more than " + std::string(share)) +
        "), e.g. " + first);
  }
  return skipped;
}

nlohmann::json skippedFramesJson(const std::vector<SkippedFrame>& skipped) {
  nlohmann::json out = nlohmann::json::array();
  for (const SkippedFrame& f : skipped)
    out.push_back({{"frame", f.frame}, {"file", f.file.string()}, {"reason", f.reason}});
  return out;
}

}  // namespace lightloc::train
