// Localizing a whole sequence frame by frame, with the next scan read from disk while the
// current one is localized, and scoring an existing trajectory file against a sequence.
#pragma once

#include "lightloc/data/manifest.h"
#include "lightloc/data/sequence.h"
#include "lightloc/localize/localizer.h"
#include "lightloc/localize/trajectory_output.h"

#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::localize {

// The sequences of `manifest`'s `split` ("test" or "train"), or only the one named `sequence` when
// given; InputError naming the manifest for an unknown split or name, or an empty selection.
std::vector<data::SequenceSpec> selectSequences(const data::Manifest& manifest, const std::string& split,
                                                const std::optional<std::string>& sequence);

// Warns on stderr when the manifest's voxel size differs from the one the model was trained with
// (the model's is used: its weights only fit that one).
void warnOnVoxelMismatch(const data::Manifest& manifest, const Localizer& localizer);

// An inclusive range of frame indices within a sequence ("a:b", "a:", ":b"); absent ends are the
// sequence's first or last frame.
struct FrameRange {
  std::optional<std::size_t> first, last;
};

// Parses "a:b" (inclusive, like a manifest's first_frame/last_frame); InputError naming `field`.
FrameRange parseFrameRange(const std::string& text, const std::string& field);

// The frames of `range` in `sequence` (InputError naming the sequence when out of range) and the
// index of its first frame, which numbers the frames in outputs.
struct SelectedFrames {
  data::Sequence sequence;
  std::size_t first_index = 0;
};
SelectedFrames selectFrames(const data::Sequence& sequence, const FrameRange& range);

// Called after each frame with (frames done, frames in all).
using FrameProgress = std::function<void(std::size_t done, std::size_t total)>;

// Localizes every frame of `selected` with `localizer`; a failed frame keeps its result (status,
// reason) and has no pose. A scan's points are read on a second thread while the previous scan
// is localized. With `oracle`, every frame runs Localizer::localizeOracle with its ground-truth
// pose from the sequence (frame key = its index in the sequence). With `truth_fitness` (eval), each
// frame also records Localizer::truthFitness at its ground-truth pose.
std::vector<TrajectoryFrame> localizeSequence(Localizer& localizer, const SelectedFrames& selected,
                                              const FrameProgress& progress = {}, const OracleOptions* oracle = nullptr,
                                              bool truth_fitness = false);

// Reads a KITTI (12 numbers a line, one line per frame of `selected`) or TUM (8 numbers a line,
// matched to the frames by timestamp within 1 ms) trajectory; the format is told by the first
// line. Frames a TUM file lacks have no pose. InputError naming the file for a wrong line count,
// a bad line or a TUM file that matches no frame.
std::vector<TrajectoryFrame> readTrajectoryForSequence(const std::filesystem::path& file,
                                                       const SelectedFrames& selected);

}  // namespace lightloc::localize
