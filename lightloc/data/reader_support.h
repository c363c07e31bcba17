// Pieces the dataset readers share: listing scan files, timestamped file names, the policy for
// frames without a pose, and the per-format entry points openSequence() dispatches to.
#pragma once

#include "lightloc/data/manifest.h"
#include "lightloc/data/pose_track.h"
#include "lightloc/data/sequence.h"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::data {

// Files in `dir` whose names end in `suffix` (e.g. ".bin", ".pcd.bin"), sorted by the integer
// before the suffix when every name has one, else by name. Throws InputError when `dir` is missing or has none.
std::vector<std::filesystem::path> listScanFiles(const std::filesystem::path& dir, const std::string& suffix);

// The integer file name before `suffix` ("1547120789640420.bin" -> 1547120789640420), or nullopt.
std::optional<int64_t> integerStem(const std::filesystem::path& file, const std::string& suffix);

// What to do with a scan whose time lies outside the pose samples: options.unposed_frames = "error" | "drop".
enum class UnposedFrames { kError, kDrop };
UnposedFrames unposedFramesPolicy(const SequenceSpec& spec);

// "<sequence path>: options" for errors about a sequence's reader options.
std::string optionsWhere(const SequenceSpec& spec);

// Builds frames for timestamped scan files posed by `track` (interpolate or nearest), applying the
// unposed-frames policy: an error names the scan, its time and the track's file and range.
std::vector<FrameInfo> poseScansFromTrack(const std::vector<std::filesystem::path>& scans,
                                          const std::vector<int64_t>& scan_times_us, const PoseTrack& track,
                                          bool interpolate, UnposedFrames policy,
                                          const Eigen::Isometry3d& sensor_in_track_frame);

// Per-format readers (files kitti_reader.cpp, oxford_reader.cpp, nclt_reader.cpp, nuscenes_reader.cpp,
// generic_reader.cpp). Each returns every frame; openSequence() applies the frame range.
Sequence openKittiSequence(const SequenceSpec& spec);
Sequence openOxfordSequence(const SequenceSpec& spec);  // formats "oxford" and "qeoxford"
Sequence openNcltSequence(const SequenceSpec& spec);
Sequence openNuscenesSequence(const SequenceSpec& spec);
Sequence openGenericSequence(const SequenceSpec& spec);

}  // namespace lightloc::data
