// Pose-file readers and writers shared across the project: KITTI 3x4 and TUM trajectories,
// KITTI times.txt and calib.txt. Writers are atomic (tmp + rename) and write doubles exactly.
#pragma once

#include <Eigen/Geometry>

#include <filesystem>
#include <string>
#include <vector>

namespace lightloc::data {

// A pose with its timestamp in seconds.
struct StampedPose {
  double timestamp = 0.0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

// Reads KITTI poses: one line per frame, 12 numbers = row-major 3x4 [R | t].
// Throws InputError naming file:line for a wrong count, a non-number or a non-rotation.
std::vector<Eigen::Isometry3d> readKittiPoses(const std::filesystem::path& file);

// Writes KITTI poses (row-major 3x4 per line) atomically.
void writeKittiPoses(const std::filesystem::path& file, const std::vector<Eigen::Isometry3d>& poses);

// Reads a TUM trajectory: "timestamp tx ty tz qx qy qz qw" per line, '#' comments allowed.
// Quaternions are normalised; timestamps must increase strictly.
std::vector<StampedPose> readTumPoses(const std::filesystem::path& file);

// Writes a TUM trajectory atomically (quaternion with qw >= 0).
void writeTumPoses(const std::filesystem::path& file, const std::vector<StampedPose>& poses);

// Reads a KITTI times.txt: one time in seconds per line, strictly increasing.
std::vector<double> readTimes(const std::filesystem::path& file);

// Reads the velodyne-to-camera-0 transform "Tr:" (row-major 3x4) from a KITTI calib.txt.
Eigen::Isometry3d readKittiCalibTr(const std::filesystem::path& file);

// Throws InputError "<file>: <what> k (t=...) is not after the previous one (t=...)" unless strictly increasing.
void checkIncreasing(const std::vector<double>& times, const std::filesystem::path& file, const std::string& what);

}  // namespace lightloc::data
