// Sequence-level localization and trajectory scoring for the CLI.
#include "lightloc/localize/sequence_localization.h"

#include "base/error.h"
#include "lightloc/data/pose_io.h"
#include "lightloc/data/text_lines.h"
#include "lightloc/model/lightloc_model.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <future>
#include <utility>

namespace lightloc::localize {

namespace {

std::optional<std::size_t> parseIndex(const std::string& text, const std::string& field, const std::string& whole) {
  if (text.empty()) return std::nullopt;
  std::size_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) {
    throw InputError(field + ": '" + whole + "' is not a frame range a:b of non-negative integers");
  }
  return value;
}

// Columns of the first data line: 12 for KITTI, 8 for TUM.
std::size_t firstLineColumns(const std::filesystem::path& file) {
  const std::vector<data::TextLine> lines = data::readTextLines(file);
  if (lines.empty()) throw InputError(file.string() + ": the trajectory has no pose");
  return data::parseNumbers(lines.front().text, data::lineLocation(file, lines.front().number)).size();
}

// Frames of `selected` with the TUM pose whose timestamp is within tolerance of theirs.
std::vector<TrajectoryFrame> matchTum(const std::filesystem::path& file, const SelectedFrames& selected) {
  constexpr double kToleranceS = 1e-3;
  const std::vector<data::StampedPose> poses = data::readTumPoses(file);  // strictly increasing
  std::vector<TrajectoryFrame> frames;
  std::size_t matched = 0;
  for (std::size_t i = 0; i < selected.sequence.size(); ++i) {
    TrajectoryFrame f{selected.first_index + i, selected.sequence.frame(i).timestamp, {}, {}, {}};
    const auto later = std::lower_bound(poses.begin(), poses.end(), f.timestamp,
                                        [](const data::StampedPose& p, double t) { return p.timestamp < t; });
    for (auto it : {later, later == poses.begin() ? poses.end() : std::prev(later)}) {
      if (it != poses.end() && std::abs(it->timestamp - f.timestamp) <= kToleranceS) {
        f.sensor_to_world = it->pose;
        break;
      }
    }
    if (f.sensor_to_world) ++matched;
    frames.push_back(f);
  }
  if (matched == 0) {
    throw InputError(file.string() + ": no timestamp matches a frame of sequence '" + selected.sequence.name() +
                     "' (within 1 ms)");
  }
  return frames;
}

}  // namespace

std::vector<data::SequenceSpec> selectSequences(const data::Manifest& manifest, const std::string& split,
                                                const std::optional<std::string>& sequence) {
  if (split != "test" && split != "train") {
    throw InputError("--split: '" + split + "' is neither 'test' nor 'train'");
  }
  const std::vector<data::SequenceSpec>& specs = split == "test" ? manifest.test : manifest.train;
  if (!sequence) {
    if (specs.empty()) throw InputError(manifest.file.string() + ": field '" + split + "' lists no sequence");
    return specs;
  }
  std::string names;
  for (const data::SequenceSpec& spec : specs) {
    if (spec.name == *sequence) return {spec};
    names += (names.empty() ? "" : ", ") + spec.name;
  }
  throw InputError(manifest.file.string() + ": no " + split + " sequence is named '" + *sequence + "' (" +
                   (names.empty() ? "there is none" : "known: " + names) + ")");
}

void warnOnVoxelMismatch(const data::Manifest& manifest, const Localizer& localizer) {
  const double model_voxel = localizer.model().config().voxels.voxel_size;
  if (std::abs(model_voxel - manifest.voxel_size) > 1e-6) {
    std::fprintf(stderr, "warning: %s: voxel_size %.3g m, but %s was trained with %.3g m voxels (used)\n",
                 manifest.file.string().c_str(), manifest.voxel_size, localizer.modelFile().string().c_str(),
                 model_voxel);
  }
}

FrameRange parseFrameRange(const std::string& text, const std::string& field) {
  const std::size_t colon = text.find(':');
  if (colon == std::string::npos || text.find(':', colon + 1) != std::string::npos) {
    throw InputError(field + ": '" + text + "' is not a frame range a:b (inclusive; a or b may be left out)");
  }
  FrameRange range{parseIndex(text.substr(0, colon), field, text), parseIndex(text.substr(colon + 1), field, text)};
  if (range.first && range.last && *range.first > *range.last) {
    throw InputError(field + ": '" + text + "' starts after it ends");
  }
  return range;
}

SelectedFrames selectFrames(const data::Sequence& sequence, const FrameRange& range) {
  if (sequence.size() == 0) throw InputError("sequence '" + sequence.name() + "' has no frame");
  const std::size_t first = range.first.value_or(0);
  const std::size_t last = range.last.value_or(sequence.size() - 1);
  return {sequence.slice(first, last), first};
}

std::vector<TrajectoryFrame> localizeSequence(Localizer& localizer, const SelectedFrames& selected,
                                              const FrameProgress& progress, const OracleOptions* oracle,
                                              bool truth_fitness) {
  const data::Sequence& sequence = selected.sequence;
  std::vector<TrajectoryFrame> frames;
  frames.reserve(sequence.size());
  auto load = [&sequence](std::size_t i) { return sequence.loadPoints(i); };
  std::future<data::PointCloud> next = std::async(std::launch::async, load, std::size_t{0});
  for (std::size_t i = 0; i < sequence.size(); ++i) {
    std::future<data::PointCloud> current = std::exchange(next, {});  // `next` is empty until refilled
    if (i + 1 < sequence.size()) next = std::async(std::launch::async, load, i + 1);
    TrajectoryFrame f{selected.first_index + i, sequence.frame(i).timestamp, {}, {}, {}};
    // A frame that cannot be read or voxelised is a failed frame, not the end of the run.
    try {
      const data::PointCloud cloud = current.get();
      f.localization = oracle ? localizer.localizeOracle(cloud.points, sequence.frame(i).sensor_to_world, *oracle,
                                                         selected.first_index + i)
                              : localizer.localize(cloud.points);
      if (truth_fitness && !oracle) {
        f.localization->truth_fitness = localizer.truthFitness(cloud.points, sequence.frame(i).sensor_to_world);
      }
    } catch (const InputError& e) {
      std::fprintf(stderr, "warning: sequence %s frame %zu: %s (counted as a failure)\n", sequence.name().c_str(),
                   selected.first_index + i, e.what());
      f.localization = LocalizationResult{};
      f.localization->status = LocalizationStatus::kUnreadable;
      f.localization->failure = e.what();
    }
    if (f.localization->ok()) f.sensor_to_world = f.localization->sensor_to_world;
    frames.push_back(std::move(f));
    if (progress) progress(i + 1, sequence.size());
  }
  return frames;
}

std::vector<TrajectoryFrame> readTrajectoryForSequence(const std::filesystem::path& file,
                                                       const SelectedFrames& selected) {
  const std::size_t columns = firstLineColumns(file);
  if (columns == 8) return matchTum(file, selected);
  if (columns != 12) {
    throw InputError(file.string() + ": the first line has " + std::to_string(columns) +
                     " numbers; a trajectory is KITTI (12 a line) or TUM (8 a line)");
  }
  const std::vector<Eigen::Isometry3d> poses = data::readKittiPoses(file);
  if (poses.size() != selected.sequence.size()) {
    throw InputError(file.string() + ": " + std::to_string(poses.size()) + " KITTI poses for the " +
                     std::to_string(selected.sequence.size()) + " frames of sequence '" + selected.sequence.name() +
                     "' (one line per frame; use a TUM file to leave frames out)");
  }
  std::vector<TrajectoryFrame> frames;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    frames.push_back({selected.first_index + i, selected.sequence.frame(i).timestamp, poses[i], {}, {}});
  }
  return frames;
}

}  // namespace lightloc::localize
