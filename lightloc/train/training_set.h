// The frames a scene is trained on: every frame of a manifest's training sequences, their poses,
// the training mean (released: mean of the training translations, reference 3.6) and the
// mean-centred positions that K-means clusters.
#pragma once

#include "lightloc/data/manifest.h"
#include "lightloc/data/sequence.h"
#include "lightloc/train/frame_screening.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace lightloc::train {

// One training frame: which sequence, which frame of it, and its sensor-to-world pose.
struct TrainingFrame {
  uint32_t sequence = 0;
  uint32_t index = 0;
  Eigen::Isometry3d sensor_to_world = Eigen::Isometry3d::Identity();
};

struct TrainingSet {
  std::vector<data::Sequence> sequences;
  std::vector<TrainingFrame> frames;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // of the training translations
  std::vector<SkippedFrame> skipped;               // frames left out by skipUnusableFrames

  // Opens the manifest's training sequences (InputError naming the manifest when there are none).
  static TrainingSet fromManifest(const data::Manifest& manifest);
  // Screens every frame (frame_screening.h), removes the unusable ones from `frames` into `skipped`
  // and recomputes `mean` over the rest; InputError naming `what` when too many are unusable.
  void skipUnusableFrames(const FrameScreeningLimits& limits, const std::string& what);
  // Mean-centred sensor positions, one per frame.
  std::vector<Eigen::Vector3d> positions() const;
  // Loads the points of frame i (thread-safe).
  data::PointCloud loadPoints(size_t i) const;
  // "sequence name, frame index" for messages.
  std::string describe(size_t i) const;
};

}  // namespace lightloc::train
