// NCLT: velodyne_sync/<utime>.bin raw scans (or velodyne_left/<utime>.bin float32 x4 after LightLoc's
// conversion), posed by velodyne_left_False.h5 or by groundtruth_<date>.csv (nearest sample, NaN rows
// dropped). As in LightLoc, the poses are the body's; the Velodyne-to-body extrinsic is only applied
// when options.sensor_to_body is given.
#include "base/error.h"
#include "lightloc/data/h5_poses.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/pose_math.h"
#include "lightloc/data/reader_support.h"
#include "lightloc/data/scan_files.h"
#include "lightloc/data/text_lines.h"

#include <cmath>
#include <string>

namespace lightloc::data {

namespace {

std::filesystem::path groundTruthFile(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  if (spec.options.contains("groundtruth")) return spec.path / requireString(spec.options, "groundtruth", where);
  const std::string name = "groundtruth_" + spec.path.filename().string() + ".csv";
  if (std::filesystem::exists(spec.path / name)) return spec.path / name;
  if (std::filesystem::exists(spec.path.parent_path() / name)) return spec.path.parent_path() / name;
  throw InputError(spec.path.string() + ": no ground-truth file " + name +
                   " here or in the parent folder "
                   "(set options.groundtruth)");
}

// groundtruth_<date>.csv: utime, x, y, z, roll, pitch, yaw per row; rows with a NaN are dropped.
PoseTrack readGroundTruthTrack(const std::filesystem::path& file) {
  std::vector<int64_t> times;
  std::vector<Eigen::Isometry3d> poses;
  for (const auto& line : readTextLines(file)) {
    const std::string where = lineLocation(file, line.number);
    const auto v = parseNumbers(line.text, where);
    if (v.size() != 7) {
      throw InputError(where + ": expected 7 columns (utime, x, y, z, roll, pitch, yaw), got " +
                       std::to_string(v.size()));
    }
    bool has_nan = false;
    for (double x : v) has_nan = has_nan || std::isnan(x);
    if (has_nan) continue;
    for (double x : v) {
      if (!std::isfinite(x)) throw InputError(where + ": infinite value");
    }
    times.push_back(static_cast<int64_t>(std::llround(v[0])));
    poses.push_back(poseFromXyzRpy(v[1], v[2], v[3], v[4], v[5], v[6]));
  }
  return PoseTrack(std::move(times), std::move(poses), file);
}

}  // namespace

Sequence openNcltSequence(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  checkKnownKeys(spec.options, {"points", "poses", "h5", "groundtruth", "sensor_to_body", "unposed_frames"}, where);
  const std::string points = optionalString(spec.options, "points", where, "raw");
  if (points != "raw" && points != "converted") {
    throw InputError(where + ".points: must be \"raw\" or \"converted\", got \"" + points + "\"");
  }
  const std::filesystem::path scan_dir = spec.path / (points == "raw" ? "velodyne_sync" : "velodyne_left");
  Eigen::Isometry3d sensor_to_body = Eigen::Isometry3d::Identity();
  if (auto v = optionalNumbers(spec.options, "sensor_to_body", where, 6)) {
    sensor_to_body = poseFromXyzRpy((*v)[0], (*v)[1], (*v)[2], (*v)[3], (*v)[4], (*v)[5]);
  }

  std::vector<FrameInfo> frames;
  const std::string source = optionalString(spec.options, "poses", where, "h5");
  if (source == "h5") {
    const auto h5 = spec.path / optionalString(spec.options, "h5", where, "velodyne_left_False.h5");
    if (!std::filesystem::exists(h5)) {
      throw InputError(h5.string() +
                       ": ground-truth file does not exist (set options.poses to \"groundtruth\" "
                       "to use groundtruth_<date>.csv instead)");
    }
    const H5Poses gt = readH5Poses(h5, H5PoseLayout::kRowMajor3x4);
    for (size_t i = 0; i < gt.poses.size(); ++i) {
      const auto scan = scan_dir / (std::to_string(gt.timestamps_us[i]) + ".bin");
      if (!std::filesystem::exists(scan)) {
        throw InputError(scan.string() + ": scan listed in " + h5.string() + " (row " + std::to_string(i) +
                         ") does not exist");
      }
      frames.push_back({static_cast<double>(gt.timestamps_us[i]) * 1e-6, gt.poses[i] * sensor_to_body, scan});
    }
  } else if (source == "groundtruth") {
    const auto scans = listScanFiles(scan_dir, ".bin");
    std::vector<int64_t> times;
    for (const auto& scan : scans) {
      const auto t = integerStem(scan, ".bin");
      if (!t) throw InputError(scan.string() + ": file name is not a utime in microseconds");
      times.push_back(*t);
    }
    const PoseTrack track = readGroundTruthTrack(groundTruthFile(spec));
    frames = poseScansFromTrack(scans, times, track, /*interpolate=*/false, unposedFramesPolicy(spec), sensor_to_body);
  } else {
    throw InputError(where + ".poses: must be \"h5\" or \"groundtruth\", got \"" + source + "\"");
  }
  PointLoader loader;
  if (points == "raw") {
    loader = [](const FrameInfo& f) { return readNcltRawScan(f.file); };
  } else {
    loader = [](const FrameInfo& f) { return readKittiScan(f.file); };
  }
  return Sequence(spec.name, std::move(frames), std::move(loader));
}

}  // namespace lightloc::data
