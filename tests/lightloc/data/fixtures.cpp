// Test fixtures written byte by byte in each dataset's format.
#include "tests/lightloc/data/fixtures.h"

#include "base/error.h"
#include "lightloc/data/warnings.h"

#include <hdf5.h>

#include <cmath>
#include <fstream>

namespace lightloc::data::test {

void writeBytes(const std::filesystem::path& file, const void* data, size_t size) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  ASSERT_TRUE(out.good()) << file;
}

void writeText(const std::filesystem::path& file, const std::string& text) {
  writeBytes(file, text.data(), text.size());
}

void writeFloats(const std::filesystem::path& file, const std::vector<float>& values) {
  writeBytes(file, values.data(), values.size() * sizeof(float));
}

void writeH5(const std::filesystem::path& file, const std::vector<int64_t>& timestamps,
             const std::vector<std::vector<double>>& pose_rows, bool as_float32) {
  std::filesystem::create_directories(file.parent_path());
  const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hsize_t n = timestamps.size();
  const hid_t time_space = H5Screate_simple(1, &n, nullptr);
  const hid_t times =
      H5Dcreate2(f, "valid_timestamps", H5T_STD_I64LE, time_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(H5Dwrite(times, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, timestamps.data()), 0);
  const hsize_t dims[2] = {pose_rows.size(), 12};
  const hid_t pose_space = H5Screate_simple(2, dims, nullptr);
  const hid_t poses = H5Dcreate2(f, "poses", as_float32 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE, pose_space, H5P_DEFAULT,
                                 H5P_DEFAULT, H5P_DEFAULT);
  std::vector<double> flat;
  for (const auto& row : pose_rows) flat.insert(flat.end(), row.begin(), row.end());
  ASSERT_GE(H5Dwrite(poses, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, flat.data()), 0);
  H5Dclose(poses);
  H5Sclose(pose_space);
  H5Dclose(times);
  H5Sclose(time_space);
  H5Fclose(f);
}

std::vector<double> rowMajor3x4(const Eigen::Isometry3d& pose) {
  std::vector<double> row;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) row.push_back(pose.matrix()(r, c));
  }
  return row;
}

Eigen::Matrix3d eulerZyx(double roll, double pitch, double yaw) {
  Eigen::Matrix3d rx, ry, rz;
  rx << 1, 0, 0, 0, std::cos(roll), -std::sin(roll), 0, std::sin(roll), std::cos(roll);
  ry << std::cos(pitch), 0, std::sin(pitch), 0, 1, 0, -std::sin(pitch), 0, std::cos(pitch);
  rz << std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1;
  return rz * ry * rx;
}

void expectInputError(const std::function<void()>& fn, std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string message = e.what();
    for (const auto& part : parts)
      EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
  }
}

WarningCapture::WarningCapture() : messages_(std::make_shared<std::vector<std::string>>()) {
  auto sink = messages_;
  previous_ = setWarningHandler([sink](const std::string& message) { sink->push_back(message); });
}

WarningCapture::~WarningCapture() { setWarningHandler(previous_); }

}  // namespace lightloc::data::test
