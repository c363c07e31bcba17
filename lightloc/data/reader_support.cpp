// Shared reader plumbing: scan listings, unposed-frame policy, pose lookup per scan.
#include "lightloc/data/reader_support.h"

#include "base/error.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/warnings.h"

#include <algorithm>
#include <charconv>

namespace lightloc::data {

std::optional<int64_t> integerStem(const std::filesystem::path& file, const std::string& suffix) {
  const std::string name = file.filename().string();
  if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return std::nullopt;
  }
  const std::string_view stem(name.data(), name.size() - suffix.size());
  int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(stem.data(), stem.data() + stem.size(), value);
  if (ec != std::errc() || ptr != stem.data() + stem.size()) return std::nullopt;
  return value;
}

std::vector<std::filesystem::path> listScanFiles(const std::filesystem::path& dir, const std::string& suffix) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) throw InputError(dir.string() + ": scan folder does not exist");
  std::vector<std::filesystem::path> files;
  size_t skipped = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    if (entry.is_regular_file()) {
      files.push_back(entry.path());
    } else {
      ++skipped;
    }
  }
  // A folder (or device) named like a scan is not one: say so rather than drop a frame unseen.
  if (skipped > 0) {
    warn(dir.string() + ": skipped " + std::to_string(skipped) + " entries named *" + suffix +
         " that are not regular files");
  }
  if (files.empty()) throw InputError(dir.string() + ": no *" + suffix + " scan files");
  const bool all_numeric =
      std::all_of(files.begin(), files.end(), [&](const auto& f) { return integerStem(f, suffix); });
  if (all_numeric) {
    // Numeric order, not name order: timestamps of different lengths must not sort as text.
    std::sort(files.begin(), files.end(),
              [&](const auto& a, const auto& b) { return *integerStem(a, suffix) < *integerStem(b, suffix); });
  } else {
    std::sort(files.begin(), files.end());
  }
  return files;
}

UnposedFrames unposedFramesPolicy(const SequenceSpec& spec) {
  const std::string policy = optionalString(spec.options, "unposed_frames", optionsWhere(spec), "error");
  if (policy == "error") return UnposedFrames::kError;
  if (policy == "drop") return UnposedFrames::kDrop;
  throw InputError(optionsWhere(spec) + ".unposed_frames: must be \"error\" or \"drop\", got \"" + policy + "\"");
}

std::string optionsWhere(const SequenceSpec& spec) { return spec.path.string() + ": options"; }

std::vector<FrameInfo> poseScansFromTrack(const std::vector<std::filesystem::path>& scans,
                                          const std::vector<int64_t>& scan_times_us, const PoseTrack& track,
                                          bool interpolate, UnposedFrames policy,
                                          const Eigen::Isometry3d& sensor_in_track_frame) {
  std::vector<FrameInfo> frames;
  frames.reserve(scans.size());
  size_t dropped = 0;
  for (size_t i = 0; i < scans.size(); ++i) {
    const int64_t t = scan_times_us[i];
    const auto pose = interpolate ? track.interpolate(t) : track.nearest(t);
    if (!pose) {
      if (policy == UnposedFrames::kDrop) {
        ++dropped;
        continue;
      }
      throw InputError(scans[i].string() + ": frame at t=" + std::to_string(t) +
                       " us has no pose: outside the pose time range [" + std::to_string(track.firstTime()) + ", " +
                       std::to_string(track.lastTime()) + "] us of " + track.source().string() +
                       " (set options.unposed_frames to \"drop\" to skip such frames)");
    }
    frames.push_back({static_cast<double>(t) * 1e-6, *pose * sensor_in_track_frame, scans[i]});
  }
  if (dropped > 0) {
    warn(track.source().string() + ": dropped " + std::to_string(dropped) + " of " + std::to_string(scans.size()) +
         " frames outside the pose time range");
  }
  return frames;
}

}  // namespace lightloc::data
