// Training frames that cannot be trained on: an unreadable scan, a scan with no usable point, or
// points the voxel grid cannot hold. One such frame used to end the whole run; training now loads
// every frame once before any other work, skips the bad ones with a warning naming the file and
// the reason, and refuses only when too many are bad. Deciding before K-means keeps a run (and its
// resume) deterministic: the skipped set is a function of the data, which the checkpoint's data
// fingerprint already covers.
#pragma once

#include "lightloc/data/sequence.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lightloc::train {

// One frame left out of training, and why.
struct SkippedFrame {
  uint32_t sequence = 0;  // index into the sequences screened
  uint32_t index = 0;     // frame of that sequence
  std::string frame;      // "<sequence name> frame <i>"
  std::filesystem::path file;
  std::string reason;
};

struct FrameScreeningLimits {
  float voxel_size = 0.25f;           // metres; with kAxisMax it bounds the packable reach
  double augment_shift_m = 0.0;       // the largest augmentation shift per axis (0 without augmentation)
  double max_skipped_fraction = 0.1;  // more bad frames than this share (or all) refuse the run
};

// Loads every frame of `sequences` once and returns the ones that cannot be trained on, each also
// reported through data::warn naming the frame, its file and the reason. Throws InputError naming
// `what` and the first bad frames when all frames or more than max_skipped_fraction of them are bad.
std::vector<SkippedFrame> screenTrainingFrames(const std::vector<data::Sequence>& sequences,
                                               const FrameScreeningLimits& limits, const std::string& what);

// The skipped frames for a training log: [{frame, file, reason}, ...].
nlohmann::json skippedFramesJson(const std::vector<SkippedFrame>& skipped);

}  // namespace lightloc::train
