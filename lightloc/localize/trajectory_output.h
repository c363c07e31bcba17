// The per-frame outcome of localizing (or scoring) a sequence, and the files it is written to:
// KITTI and TUM trajectories readable by evo, and a per-frame CSV table.
#pragma once

#include "lightloc/localize/localizer.h"
#include "lightloc/localize/metrics.h"

#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::localize {

// One frame of a localized or scored sequence.
struct TrajectoryFrame {
  std::size_t frame = 0;                             // index within the manifest's sequence (after its first_frame)
  double timestamp = 0.0;                            // seconds, from the sequence
  std::optional<Eigen::Isometry3d> sensor_to_world;  // absent: failed (localizer) or missing (file)
  std::optional<LocalizationResult> localization;    // the localizer's result, when it ran
  std::optional<PoseError> error;                    // against the ground truth, when evaluated
  // eval only: the class whose centre is nearest the true position in x-y (how labels are made).
  std::optional<uint32_t> true_class;
};

// "ok", a localizer status name, or "missing" for a frame a scored trajectory file lacks.
std::string frameStatus(const TrajectoryFrame& frame);

// Where the files of `sequence` go in `dir`: <dir>/<sequence><suffix>. InputError for a sequence
// name that is not a plain file name (it would escape `dir`).
std::filesystem::path sequenceOutputPath(const std::filesystem::path& dir, const std::string& sequence,
                                         const std::string& suffix);

// Paths of the two trajectory files written for one sequence.
struct TrajectoryFiles {
  std::filesystem::path kitti;
  std::filesystem::path tum;
};

// Writes the posed frames as <dir>/<name><tag>.kitti.txt and .tum.txt, atomically. Frames without
// a pose are left out of both (TUM keeps the association through timestamps; the caller writes a
// ground-truth KITTI file of the same frames for evo).
TrajectoryFiles writeTrajectories(const std::filesystem::path& dir, const std::string& name,
                                  const std::vector<TrajectoryFrame>& frames, const std::string& tag = "");

// Writes the same files for the ground truth `poses` of the posed frames only (one per frame).
TrajectoryFiles writeGroundTruthTrajectories(const std::filesystem::path& dir, const std::string& name,
                                             const std::vector<TrajectoryFrame>& frames,
                                             const std::vector<Eigen::Isometry3d>& poses);

// Writes the per-frame CSV (header + one row per frame; columns in docs/localization.md),
// atomically. Columns a frame has no value for are left empty.
void writeFrameCsv(const std::filesystem::path& path, const std::vector<TrajectoryFrame>& frames);

}  // namespace lightloc::localize
