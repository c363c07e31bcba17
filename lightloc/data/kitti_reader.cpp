// KITTI odometry layout: <seq>/velodyne/*.bin, poses (poses.txt or KITTI's ../../poses/<seq>.txt),
// optional times.txt and calib.txt. Poses are sensor-to-world, or camera-0 poses converted with Tr.
#include "base/error.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/pose_io.h"
#include "lightloc/data/reader_support.h"
#include "lightloc/data/scan_files.h"

#include <string>

namespace lightloc::data {

namespace {

std::filesystem::path findPoseFile(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  if (spec.options.contains("poses")) {
    const auto file = spec.path / optionalString(spec.options, "poses", where, "");
    if (!std::filesystem::exists(file)) throw InputError(file.string() + ": pose file (options.poses) does not exist");
    return file;
  }
  const auto local = spec.path / "poses.txt";
  if (std::filesystem::exists(local)) return local;
  // KITTI's own tree keeps ground truth apart: dataset/poses/00.txt next to dataset/sequences/00/.
  const auto kitti_tree = spec.path.parent_path().parent_path() / "poses" / (spec.path.filename().string() + ".txt");
  if (std::filesystem::exists(kitti_tree)) return kitti_tree;
  throw InputError(spec.path.string() + ": no pose file: neither " + local.string() + " nor " + kitti_tree.string() +
                   " exists (set options.poses)");
}

}  // namespace

Sequence openKittiSequence(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  checkKnownKeys(spec.options, {"poses", "pose_frame", "calib", "times", "frame_period"}, where);
  const auto scans = listScanFiles(spec.path / "velodyne", ".bin");
  const auto pose_file = findPoseFile(spec);
  auto poses = readKittiPoses(pose_file);
  if (poses.size() < scans.size()) {
    throw InputError(scans[poses.size()].string() + ": frame " + std::to_string(poses.size()) +
                     " has no pose: " + pose_file.string() + " has " + std::to_string(poses.size()) + " poses for " +
                     std::to_string(scans.size()) + " scans");
  }
  if (poses.size() > scans.size()) {
    throw InputError(pose_file.string() + ": " + std::to_string(poses.size()) + " poses but only " +
                     std::to_string(scans.size()) + " scans in " + (spec.path / "velodyne").string());
  }

  const std::string pose_frame = optionalString(spec.options, "pose_frame", where, "sensor");
  if (pose_frame == "camera") {
    const auto calib = spec.path / optionalString(spec.options, "calib", where, "calib.txt");
    const Eigen::Isometry3d tr = readKittiCalibTr(calib);  // velodyne -> camera 0
    // World = the velodyne frame of the first scan (z up), as SemanticKITTI does.
    const Eigen::Isometry3d tr_inv = tr.inverse();
    for (auto& pose : poses) pose = tr_inv * pose * tr;
  } else if (pose_frame != "sensor") {
    throw InputError(where + ".pose_frame: must be \"sensor\" or \"camera\", got \"" + pose_frame + "\"");
  }

  std::vector<double> times;
  const auto times_file = spec.path / optionalString(spec.options, "times", where, "times.txt");
  if (spec.options.contains("times") || std::filesystem::exists(times_file)) {
    times = readTimes(times_file);
    if (times.size() != scans.size()) {
      throw InputError(times_file.string() + ": " + std::to_string(times.size()) + " times for " +
                       std::to_string(scans.size()) + " scans");
    }
  } else {
    const double period = optionalNumber(spec.options, "frame_period", where, 0.1);
    if (!(period > 0.0)) throw InputError(where + ".frame_period: must be positive");
    for (size_t i = 0; i < scans.size(); ++i) times.push_back(static_cast<double>(i) * period);
  }

  std::vector<FrameInfo> frames;
  frames.reserve(scans.size());
  for (size_t i = 0; i < scans.size(); ++i) frames.push_back({times[i], poses[i], scans[i]});
  return Sequence(spec.name, std::move(frames), [](const FrameInfo& f) { return readKittiScan(f.file); });
}

}  // namespace lightloc::data
