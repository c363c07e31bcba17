// Oxford Radar RobotCar and QEOxford: velodyne_left/<unix us>.bin (planar float32) posed either by
// the LightLoc/SGLoc .h5 ground truth or by gps/ins.csv interpolated at the scan times through the
// SDK extrinsics chain (velodyne_left and ins, both given in the stereo-camera frame).
#include "base/error.h"
#include "lightloc/data/h5_poses.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/pose_math.h"
#include "lightloc/data/reader_support.h"
#include "lightloc/data/scan_files.h"
#include "lightloc/data/text_lines.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace lightloc::data {

namespace {

// robotcar-dataset-sdk extrinsics/*.txt: x y z roll pitch yaw of each sensor in the stereo-camera frame.
constexpr std::array<double, 6> kVelodyneLeftExtrinsics = {-0.60072,   -0.34077,  -0.26837,
                                                           -0.0053948, -0.041998, -3.1337};
constexpr std::array<double, 6> kInsExtrinsics = {-1.7132, 0.1181, 1.1948, -0.0125, 0.0400, 0.0050};

Eigen::Isometry3d extrinsic(const SequenceSpec& spec, const char* key, const std::array<double, 6>& fallback) {
  std::array<double, 6> v = fallback;
  if (spec.options.contains("extrinsics")) {
    const auto& ext = spec.options.at("extrinsics");
    const std::string where = optionsWhere(spec) + ".extrinsics";
    checkKnownKeys(ext, {"velodyne_left", "ins"}, where);
    if (auto given = optionalNumbers(ext, key, where, 6)) std::copy(given->begin(), given->end(), v.begin());
  }
  return poseFromXyzRpy(v[0], v[1], v[2], v[3], v[4], v[5]);
}

// Parses gps/ins.csv (columns found by header name) into a pose track of T_world_ins.
PoseTrack readInsTrack(const std::filesystem::path& file) {
  const auto lines = readTextLines(file, 0);
  if (lines.empty()) throw InputError(file.string() + ": empty INS file");
  const auto header = splitFields(lines.front().text, ',');
  const char* needed[] = {"timestamp", "northing", "easting", "down", "roll", "pitch", "yaw"};
  std::array<size_t, 7> column{};
  for (size_t k = 0; k < 7; ++k) {
    const auto it = std::find(header.begin(), header.end(), needed[k]);
    if (it == header.end()) {
      throw InputError(lineLocation(file, lines.front().number) + ": header has no column '" + needed[k] + "'");
    }
    column[k] = static_cast<size_t>(it - header.begin());
  }
  std::vector<int64_t> times;
  std::vector<Eigen::Isometry3d> poses;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::string where = lineLocation(file, lines[i].number);
    const auto fields = splitFields(lines[i].text, ',');
    if (fields.size() != header.size()) {
      throw InputError(where + ": expected " + std::to_string(header.size()) + " columns, got " +
                       std::to_string(fields.size()));
    }
    std::array<double, 7> v{};
    for (size_t k = 0; k < 7; ++k) {
      const auto parsed = parseNumbers(fields[column[k]], where + ": column " + needed[k]);
      if (parsed.size() != 1 || !std::isfinite(parsed[0])) {
        throw InputError(where + ": column " + needed[k] + ": expected one finite number");
      }
      v[k] = parsed[0];
    }
    times.push_back(static_cast<int64_t>(std::llround(v[0])));
    poses.push_back(poseFromXyzRpy(v[1], v[2], v[3], v[4], v[5], v[6]));
  }
  return PoseTrack(std::move(times), std::move(poses), file);
}

std::vector<FrameInfo> framesFromH5(const SequenceSpec& spec, const std::filesystem::path& h5, H5PoseLayout layout) {
  const H5Poses gt = readH5Poses(h5, layout);
  std::vector<FrameInfo> frames;
  frames.reserve(gt.poses.size());
  for (size_t i = 0; i < gt.poses.size(); ++i) {
    const auto scan = spec.path / "velodyne_left" / (std::to_string(gt.timestamps_us[i]) + ".bin");
    if (!std::filesystem::exists(scan)) {
      throw InputError(scan.string() + ": scan listed in " + h5.string() + " (row " + std::to_string(i) +
                       ") does not exist");
    }
    frames.push_back({static_cast<double>(gt.timestamps_us[i]) * 1e-6, gt.poses[i], scan});
  }
  return frames;
}

std::vector<FrameInfo> framesFromIns(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  const auto scans = listScanFiles(spec.path / "velodyne_left", ".bin");
  std::vector<int64_t> times;
  for (const auto& scan : scans) {
    const auto t = integerStem(scan, ".bin");
    if (!t) throw InputError(scan.string() + ": file name is not a UNIX timestamp in microseconds");
    times.push_back(*t);
  }
  const PoseTrack track = readInsTrack(spec.path / optionalString(spec.options, "ins", where, "gps/ins.csv"));
  const Eigen::Isometry3d ins_to_laser =
      extrinsic(spec, "ins", kInsExtrinsics).inverse() * extrinsic(spec, "velodyne_left", kVelodyneLeftExtrinsics);
  return poseScansFromTrack(scans, times, track, /*interpolate=*/true, unposedFramesPolicy(spec), ins_to_laser);
}

}  // namespace

Sequence openOxfordSequence(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  std::vector<FrameInfo> frames;
  if (spec.format == "qeoxford") {
    checkKnownKeys(spec.options, {"h5"}, where);
    const auto h5 = spec.path / optionalString(spec.options, "h5", where, "velodyne_left_calibrateFalse.h5");
    frames = framesFromH5(spec, h5, H5PoseLayout::kRotationThenTranslation);
  } else {
    checkKnownKeys(spec.options, {"poses", "h5", "ins", "extrinsics", "unposed_frames"}, where);
    const std::string source = optionalString(spec.options, "poses", where, "h5");
    if (source == "h5") {
      const auto h5 = spec.path / optionalString(spec.options, "h5", where, "velodyne_left_False.h5");
      if (!std::filesystem::exists(h5)) {
        throw InputError(h5.string() +
                         ": ground-truth file does not exist (set options.poses to \"ins\" to "
                         "interpolate gps/ins.csv instead)");
      }
      frames = framesFromH5(spec, h5, H5PoseLayout::kRowMajor3x4);
    } else if (source == "ins") {
      frames = framesFromIns(spec);
    } else {
      throw InputError(where + ".poses: must be \"h5\" or \"ins\", got \"" + source + "\"");
    }
  }
  return Sequence(spec.name, std::move(frames), [](const FrameInfo& f) { return readOxfordScan(f.file); });
}

}  // namespace lightloc::data
