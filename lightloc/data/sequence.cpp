// The Sequence container and the format dispatch of openSequence().
#include "lightloc/data/sequence.h"

#include "base/error.h"
#include "lightloc/data/pose_io.h"
#include "lightloc/data/pose_math.h"
#include "lightloc/data/reader_support.h"

#include <string>

namespace lightloc::data {

Sequence::Sequence(std::string name, std::vector<FrameInfo> frames, PointLoader loader)
    : name_(std::move(name)), frames_(std::move(frames)), loader_(std::move(loader)) {
  if (frames_.empty()) throw InputError("sequence " + name_ + ": no frames");
  if (!loader_) throw Error("sequence " + name_ + ": no point loader");
  // The readers check their own poses with file and line; this catches the formats that cannot.
  for (size_t i = 0; i < frames_.size(); ++i) {
    checkTranslation(frames_[i].sensor_to_world.translation(),
                     frames_[i].file.string() + ": pose of frame " + std::to_string(i) + " of sequence " + name_);
  }
  for (size_t i = 1; i < frames_.size(); ++i) {
    if (!(frames_[i].timestamp > frames_[i - 1].timestamp)) {
      throw InputError(frames_[i].file.string() + ": non-monotonic timestamps: frame " + std::to_string(i) +
                       " of sequence " + name_ + " is not after frame " + std::to_string(i - 1) + " (" +
                       frames_[i - 1].file.string() + ")");
    }
  }
}

const FrameInfo& Sequence::frame(size_t i) const {
  if (i >= frames_.size()) {
    throw Error("sequence " + name_ + ": frame " + std::to_string(i) + " out of range (size " +
                std::to_string(frames_.size()) + ")");
  }
  return frames_[i];
}

PointCloud Sequence::loadPoints(size_t i) const { return loader_(frame(i)); }

double Sequence::duration() const { return frames_.back().timestamp - frames_.front().timestamp; }

double Sequence::pathLength() const {
  double length = 0.0;
  for (size_t i = 1; i < frames_.size(); ++i) {
    length += (frames_[i].sensor_to_world.translation() - frames_[i - 1].sensor_to_world.translation()).norm();
  }
  return length;
}

Sequence Sequence::slice(size_t first, size_t last) const {
  if (first > last || last >= frames_.size()) {
    throw InputError("sequence " + name_ + ": frame range " + std::to_string(first) + ".." + std::to_string(last) +
                     " is outside 0.." + std::to_string(frames_.size() - 1));
  }
  return Sequence(name_, std::vector<FrameInfo>(frames_.begin() + first, frames_.begin() + last + 1), loader_);
}

Sequence openSequence(const SequenceSpec& spec) {
  Sequence all = [&spec] {
    if (spec.format == "kitti") return openKittiSequence(spec);
    if (spec.format == "oxford" || spec.format == "qeoxford") return openOxfordSequence(spec);
    if (spec.format == "nclt") return openNcltSequence(spec);
    if (spec.format == "nuscenes") return openNuscenesSequence(spec);
    if (spec.format == "generic") return openGenericSequence(spec);
    throw InputError(spec.path.string() + ": unknown sequence format \"" + spec.format + "\"");
  }();
  if (!spec.first_frame && !spec.last_frame) return all;
  const size_t first = spec.first_frame.value_or(0);
  const size_t last = spec.last_frame.value_or(all.size() - 1);
  if (first > last || last >= all.size()) {
    throw InputError(spec.path.string() + ": first_frame/last_frame " + std::to_string(first) + ".." +
                     std::to_string(last) + " is outside the sequence's frames 0.." + std::to_string(all.size() - 1));
  }
  return all.slice(first, last);
}

std::vector<Sequence> openSequences(const std::vector<SequenceSpec>& specs) {
  std::vector<Sequence> sequences;
  sequences.reserve(specs.size());
  for (const auto& spec : specs) sequences.push_back(openSequence(spec));
  return sequences;
}

}  // namespace lightloc::data
