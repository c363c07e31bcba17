// Training frames from a manifest.
#include "lightloc/train/training_set.h"

#include "base/error.h"

#include <set>
#include <utility>

namespace lightloc::train {

TrainingSet TrainingSet::fromManifest(const data::Manifest& manifest) {
  if (manifest.train.empty()) {
    throw InputError(manifest.file.string() + ": field 'train' lists no sequence to train on");
  }
  TrainingSet set;
  set.sequences = data::openSequences(manifest.train);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t s = 0; s < set.sequences.size(); ++s) {
    const data::Sequence& seq = set.sequences[s];
    for (size_t i = 0; i < seq.size(); ++i) {
      TrainingFrame f;
      f.sequence = static_cast<uint32_t>(s);
      f.index = static_cast<uint32_t>(i);
      f.sensor_to_world = seq.frame(i).sensor_to_world;
      sum += f.sensor_to_world.translation();
      set.frames.push_back(f);
    }
  }
  if (set.frames.empty()) throw InputError(manifest.file.string() + ": the training sequences hold no frame");
  set.mean = sum / static_cast<double>(set.frames.size());
  return set;
}

void TrainingSet::skipUnusableFrames(const FrameScreeningLimits& limits, const std::string& what) {
  skipped = screenTrainingFrames(sequences, limits, what);
  if (skipped.empty()) return;
  std::set<std::pair<uint32_t, uint32_t>> bad;
  for (const SkippedFrame& s : skipped) bad.emplace(s.sequence, s.index);
  std::vector<TrainingFrame> kept;
  for (const TrainingFrame& f : frames) {
    if (!bad.count({f.sequence, f.index})) kept.push_back(f);
  }
  frames = std::move(kept);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const TrainingFrame& f : frames) sum += f.sensor_to_world.translation();
  mean = sum / static_cast<double>(frames.size());  // screening leaves at least one frame
}

std::vector<Eigen::Vector3d> TrainingSet::positions() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(frames.size());
  for (const TrainingFrame& f : frames) out.push_back(f.sensor_to_world.translation() - mean);
  return out;
}

data::PointCloud TrainingSet::loadPoints(size_t i) const {
  const TrainingFrame& f = frames.at(i);
  return sequences.at(f.sequence).loadPoints(f.index);
}

std::string TrainingSet::describe(size_t i) const {
  const TrainingFrame& f = frames.at(i);
  return sequences.at(f.sequence).name() + " frame " + std::to_string(f.index);
}

}  // namespace lightloc::train
