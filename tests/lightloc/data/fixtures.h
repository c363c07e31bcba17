// Small file writers for the data-layer tests: each writes a dataset file in its exact on-disk format
// (independently of the readers under test), plus an assertion that an InputError names what it should.
#pragma once

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

namespace lightloc::data::test {

// Writes raw bytes / text to `file`, creating parent folders.
void writeBytes(const std::filesystem::path& file, const void* data, size_t size);
void writeText(const std::filesystem::path& file, const std::string& text);

// Writes float32 values as they are (little-endian host).
void writeFloats(const std::filesystem::path& file, const std::vector<float>& values);

// Writes a LightLoc/SGLoc ground-truth .h5: valid_timestamps int64 [N] and poses [N, 12] of
// float64 (as_float32 = false) or float32, through the HDF5 C API.
void writeH5(const std::filesystem::path& file, const std::vector<int64_t>& timestamps,
             const std::vector<std::vector<double>>& pose_rows, bool as_float32);

// The 12 row-major 3x4 numbers of `pose`.
std::vector<double> rowMajor3x4(const Eigen::Isometry3d& pose);

// Rz(yaw) Ry(pitch) Rx(roll) written out with cos/sin, independently of the library's Euler helper.
Eigen::Matrix3d eulerZyx(double roll, double pitch, double yaw);

// Runs `fn`, expecting an InputError whose message contains every string in `parts`.
void expectInputError(const std::function<void()>& fn, std::initializer_list<std::string> parts);

// Captures warnings for the lifetime of the object (restores the previous handler after).
class WarningCapture {
 public:
  WarningCapture();
  ~WarningCapture();
  const std::vector<std::string>& messages() const { return *messages_; }

 private:
  std::shared_ptr<std::vector<std::string>> messages_;
  std::function<void(const std::string&)> previous_;
};

}  // namespace lightloc::data::test
