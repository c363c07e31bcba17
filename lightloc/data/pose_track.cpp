// Pose lookup at arbitrary timestamps; integer microseconds keep the interpolation weight exact.
#include "lightloc/data/pose_track.h"

#include "base/error.h"
#include "lightloc/data/pose_math.h"

#include <algorithm>
#include <string>

namespace lightloc::data {

PoseTrack::PoseTrack(std::vector<int64_t> times_us, std::vector<Eigen::Isometry3d> poses, std::filesystem::path source)
    : times_(std::move(times_us)), poses_(std::move(poses)), source_(std::move(source)) {
  if (times_.empty()) throw InputError(source_.string() + ": no pose samples");
  if (times_.size() != poses_.size()) {
    throw InputError(source_.string() + ": " + std::to_string(times_.size()) + " timestamps but " +
                     std::to_string(poses_.size()) + " poses");
  }
  for (size_t i = 1; i < times_.size(); ++i) {
    if (times_[i] <= times_[i - 1]) {
      throw InputError(source_.string() + ": non-monotonic timestamps: sample " + std::to_string(i) + " (" +
                       std::to_string(times_[i]) + ") is not after sample " + std::to_string(i - 1) + " (" +
                       std::to_string(times_[i - 1]) + ")");
    }
  }
}

std::optional<Eigen::Isometry3d> PoseTrack::interpolate(int64_t time_us) const {
  if (time_us < times_.front() || time_us > times_.back()) return std::nullopt;
  const size_t upper = std::lower_bound(times_.begin(), times_.end(), time_us) - times_.begin();
  if (times_[upper] == time_us) return poses_[upper];
  const size_t lower = upper - 1;
  const double s = static_cast<double>(time_us - times_[lower]) / static_cast<double>(times_[upper] - times_[lower]);
  return interpolatePose(poses_[lower], poses_[upper], s);
}

std::optional<Eigen::Isometry3d> PoseTrack::nearest(int64_t time_us) const {
  if (time_us < times_.front() || time_us > times_.back()) return std::nullopt;
  const size_t upper = std::lower_bound(times_.begin(), times_.end(), time_us) - times_.begin();
  if (times_[upper] == time_us || upper == 0) return poses_[upper];
  const size_t lower = upper - 1;
  return (time_us - times_[lower] <= times_[upper] - time_us) ? poses_[lower] : poses_[upper];
}

}  // namespace lightloc::data
