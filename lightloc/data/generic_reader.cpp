// Generic sequences: a folder of PCD, PLY or KITTI .bin point files paired in sorted order with a
// TUM trajectory (timestamps from the file) or KITTI poses (times from a times file or a fixed period).
#include "base/error.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/pose_io.h"
#include "lightloc/data/reader_support.h"
#include "lightloc/data/scan_files.h"

#include <string>

namespace lightloc::data {

namespace {

bool folderHas(const std::filesystem::path& dir, const std::string& extension) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.is_regular_file() && entry.path().extension() == extension) return true;
  }
  return false;
}

std::string pointExtension(const SequenceSpec& spec, const std::filesystem::path& dir) {
  const std::string where = optionsWhere(spec);
  if (spec.options.contains("extension")) {
    const std::string ext = requireString(spec.options, "extension", where);
    if (ext != ".pcd" && ext != ".ply" && ext != ".bin") {
      throw InputError(where + ".extension: must be \".pcd\", \".ply\" or \".bin\", got \"" + ext + "\"");
    }
    return ext;
  }
  if (!std::filesystem::is_directory(dir)) throw InputError(dir.string() + ": point folder does not exist");
  const bool pcd = folderHas(dir, ".pcd"), ply = folderHas(dir, ".ply");
  if (pcd && ply) throw InputError(dir.string() + ": holds both .pcd and .ply files (set options.extension)");
  if (!pcd && !ply) throw InputError(dir.string() + ": no .pcd or .ply point files (set options.extension for .bin)");
  return pcd ? ".pcd" : ".ply";
}

}  // namespace

Sequence openGenericSequence(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  checkKnownKeys(spec.options, {"points", "extension", "poses", "pose_format", "times", "frame_period"}, where);
  const auto dir = spec.path / optionalString(spec.options, "points", where, ".");
  const auto scans = listScanFiles(dir, pointExtension(spec, dir));
  const auto pose_file = spec.path / requireString(spec.options, "poses", where);
  const std::string pose_format = requireString(spec.options, "pose_format", where);

  std::vector<double> times;
  std::vector<Eigen::Isometry3d> poses;
  if (pose_format == "tum") {
    for (const auto& stamped : readTumPoses(pose_file)) {
      times.push_back(stamped.timestamp);
      poses.push_back(stamped.pose);
    }
  } else if (pose_format == "kitti") {
    poses = readKittiPoses(pose_file);
    if (spec.options.contains("times")) {
      const auto times_file = spec.path / requireString(spec.options, "times", where);
      times = readTimes(times_file);
      if (times.size() != poses.size()) {
        throw InputError(times_file.string() + ": " + std::to_string(times.size()) + " times for " +
                         std::to_string(poses.size()) + " poses in " + pose_file.string());
      }
    } else {
      const double period = optionalNumber(spec.options, "frame_period", where, 0.1);
      if (!(period > 0.0)) throw InputError(where + ".frame_period: must be positive");
      for (size_t i = 0; i < poses.size(); ++i) times.push_back(static_cast<double>(i) * period);
    }
  } else {
    throw InputError(where + ".pose_format: must be \"tum\" or \"kitti\", got \"" + pose_format + "\"");
  }
  if (poses.size() < scans.size()) {
    throw InputError(scans[poses.size()].string() + ": frame " + std::to_string(poses.size()) +
                     " has no pose: " + pose_file.string() + " has " + std::to_string(poses.size()) + " poses for " +
                     std::to_string(scans.size()) + " point files");
  }
  if (poses.size() > scans.size()) {
    throw InputError(pose_file.string() + ": " + std::to_string(poses.size()) + " poses but only " +
                     std::to_string(scans.size()) + " point files in " + dir.string());
  }
  std::vector<FrameInfo> frames;
  frames.reserve(scans.size());
  for (size_t i = 0; i < scans.size(); ++i) frames.push_back({times[i], poses[i], scans[i]});
  return Sequence(spec.name, std::move(frames), [](const FrameInfo& f) { return readPointFile(f.file); });
}

}  // namespace lightloc::data
