// KITTI / TUM pose files: parsing with file:line errors, exact writing.
#include "lightloc/data/pose_io.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/pose_math.h"
#include "lightloc/data/text_lines.h"

#include <cmath>
#include <string>

namespace lightloc::data {

std::vector<Eigen::Isometry3d> readKittiPoses(const std::filesystem::path& file) {
  std::vector<Eigen::Isometry3d> poses;
  for (const auto& line : readTextLines(file)) {
    const std::string where = lineLocation(file, line.number);
    const auto values = parseNumbers(line.text, where);
    if (values.size() != 12) {
      throw InputError(where + ": expected 12 numbers (row-major 3x4 pose), got " + std::to_string(values.size()));
    }
    poses.push_back(poseFromRowMajor3x4(values.data(), where));
  }
  if (poses.empty()) throw InputError(file.string() + ": no poses");
  return poses;
}

void writeKittiPoses(const std::filesystem::path& file, const std::vector<Eigen::Isometry3d>& poses) {
  std::string text;
  for (const auto& pose : poses) {
    const Eigen::Matrix<double, 3, 4> m = pose.matrix().topRows<3>();
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 4; ++col) {
        text += formatDouble(m(row, col));
        text += (row == 2 && col == 3) ? '\n' : ' ';
      }
    }
  }
  writeFileAtomically(file, text);
}

std::vector<StampedPose> readTumPoses(const std::filesystem::path& file) {
  std::vector<StampedPose> poses;
  std::vector<double> times;
  for (const auto& line : readTextLines(file)) {
    const std::string where = lineLocation(file, line.number);
    const auto v = parseNumbers(line.text, where);
    if (v.size() != 8) {
      throw InputError(where + ": expected 8 numbers (timestamp tx ty tz qx qy qz qw), got " +
                       std::to_string(v.size()));
    }
    for (double x : v) {
      if (!std::isfinite(x)) throw InputError(where + ": NaN or infinite value");
    }
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-2) {
      throw InputError(where + ": quaternion norm " + std::to_string(q.norm()) + " is not 1");
    }
    StampedPose stamped;
    stamped.timestamp = v[0];
    stamped.pose.linear() = q.normalized().toRotationMatrix();
    stamped.pose.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    checkTranslation(stamped.pose.translation(), where);
    poses.push_back(stamped);
    times.push_back(v[0]);
  }
  if (poses.empty()) throw InputError(file.string() + ": no poses");
  checkIncreasing(times, file, "timestamp");
  return poses;
}

void writeTumPoses(const std::filesystem::path& file, const std::vector<StampedPose>& poses) {
  std::string text;
  for (const auto& stamped : poses) {
    Eigen::Quaterniond q(stamped.pose.linear());
    q.normalize();
    if (q.w() < 0) q.coeffs() *= -1.0;
    const Eigen::Vector3d t = stamped.pose.translation();
    for (double x : {stamped.timestamp, t.x(), t.y(), t.z(), q.x(), q.y(), q.z()}) text += formatDouble(x) + ' ';
    text += formatDouble(q.w()) + '\n';
  }
  writeFileAtomically(file, text);
}

std::vector<double> readTimes(const std::filesystem::path& file) {
  std::vector<double> times;
  for (const auto& line : readTextLines(file)) {
    const std::string where = lineLocation(file, line.number);
    const auto v = parseNumbers(line.text, where);
    if (v.size() != 1) throw InputError(where + ": expected one time in seconds, got " + std::to_string(v.size()));
    if (!std::isfinite(v[0])) throw InputError(where + ": NaN or infinite time");
    times.push_back(v[0]);
  }
  if (times.empty()) throw InputError(file.string() + ": no times");
  checkIncreasing(times, file, "time");
  return times;
}

Eigen::Isometry3d readKittiCalibTr(const std::filesystem::path& file) {
  for (const auto& line : readTextLines(file)) {
    const size_t colon = line.text.find(':');
    if (colon == std::string::npos) continue;
    const size_t first = line.text.find_first_not_of(" \t");
    const auto key = line.text.substr(first, colon - first);
    if (key != "Tr" && key != "Tr_velo_to_cam") continue;
    const std::string where = lineLocation(file, line.number);
    const auto values = parseNumbers(std::string_view(line.text).substr(colon + 1), where);
    if (values.size() != 12) {
      throw InputError(where + ": Tr: expected 12 numbers (row-major 3x4), got " + std::to_string(values.size()));
    }
    return poseFromRowMajor3x4(values.data(), where + ": Tr");
  }
  throw InputError(file.string() + ": no \"Tr:\" line (velodyne-to-camera calibration)");
}

void checkIncreasing(const std::vector<double>& times, const std::filesystem::path& file, const std::string& what) {
  for (size_t i = 1; i < times.size(); ++i) {
    if (!(times[i] > times[i - 1])) {
      throw InputError(file.string() + ": non-monotonic timestamps: " + what + " " + std::to_string(i) + " (" +
                       formatDouble(times[i]) + ") is not after " + what + " " + std::to_string(i - 1) + " (" +
                       formatDouble(times[i - 1]) + ")");
    }
  }
}

}  // namespace lightloc::data
