// A pose signal sampled at strictly increasing integer timestamps (microseconds), queried at
// LiDAR timestamps: interpolated (Oxford INS) or nearest sample (NCLT ground truth).
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

namespace lightloc::data {

class PoseTrack {
 public:
  // Takes samples sorted by time; throws InputError naming `source` when empty, mismatched or non-monotonic.
  PoseTrack(std::vector<int64_t> times_us, std::vector<Eigen::Isometry3d> poses, std::filesystem::path source);

  // Linear position + slerp rotation between the bracketing samples; nullopt outside [first, last].
  std::optional<Eigen::Isometry3d> interpolate(int64_t time_us) const;
  // The sample closest in time (ties go to the earlier one); nullopt outside [first, last].
  std::optional<Eigen::Isometry3d> nearest(int64_t time_us) const;

  // First and last sample times.
  int64_t firstTime() const { return times_.front(); }
  int64_t lastTime() const { return times_.back(); }
  // The file the samples came from, for error messages.
  const std::filesystem::path& source() const { return source_; }

 private:
  std::vector<int64_t> times_;
  std::vector<Eigen::Isometry3d> poses_;
  std::filesystem::path source_;
};

}  // namespace lightloc::data
