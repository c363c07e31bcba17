// Fixed-record binary scan formats (KITTI, Oxford, NCLT, nuScenes) and extension dispatch.
#include "lightloc/data/scan_files.h"

#include "base/error.h"
#include "lightloc/data/binary_file.h"

#include <cstdint>
#include <cstring>
#include <string>

namespace lightloc::data {

namespace {

// Reads `file` as float32 values, requiring a whole number of `record_floats`-value records.
std::vector<float> readFloatRecords(const std::filesystem::path& file, size_t record_floats) {
  const std::string bytes = readFileBytes(file);
  const size_t record_bytes = record_floats * sizeof(float);
  if (bytes.size() % record_bytes != 0) {
    throw InputError(file.string() + ": size " + std::to_string(bytes.size()) + " bytes is not a multiple of the " +
                     std::to_string(record_bytes) + "-byte record (" + std::to_string(record_floats) + " x float32)");
  }
  std::vector<float> values(bytes.size() / sizeof(float));
  // An empty file leaves values.data() null, which memcpy must not get even for 0 bytes.
  if (!values.empty()) std::memcpy(values.data(), bytes.data(), bytes.size());
  return values;
}

// KITTI and nuScenes: interleaved records whose first four floats are x, y, z, intensity.
PointCloud readInterleaved(const std::filesystem::path& file, size_t record_floats) {
  const auto values = readFloatRecords(file, record_floats);
  PointCloud cloud;
  cloud.points.reserve(values.size() / record_floats);
  for (size_t i = 0; i + record_floats <= values.size(); i += record_floats) {
    addPoint(cloud, values[i], values[i + 1], values[i + 2], values[i + 3]);
  }
  return finishScan(std::move(cloud), file);
}

}  // namespace

PointCloud readKittiScan(const std::filesystem::path& file) { return readInterleaved(file, 4); }

PointCloud readNuscenesScan(const std::filesystem::path& file) { return readInterleaved(file, 5); }

PointCloud readOxfordScan(const std::filesystem::path& file) {
  const auto values = readFloatRecords(file, 4);
  const size_t n = values.size() / 4;
  PointCloud cloud;
  cloud.points.reserve(n);
  for (size_t i = 0; i < n; ++i) addPoint(cloud, values[i], values[n + i], values[2 * n + i], values[3 * n + i]);
  return finishScan(std::move(cloud), file);
}

PointCloud readNcltRawScan(const std::filesystem::path& file) {
  constexpr size_t kRecordBytes = 8;
  constexpr float kScale = 0.005f;
  constexpr float kOffset = -100.0f;
  const std::string bytes = readFileBytes(file);
  if (bytes.size() % kRecordBytes != 0) {
    throw InputError(file.string() + ": size " + std::to_string(bytes.size()) +
                     " bytes is not a multiple of the 8-byte NCLT record (uint16 x, y, z, uint8 intensity, laser)");
  }
  PointCloud cloud;
  cloud.points.reserve(bytes.size() / kRecordBytes);
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  for (size_t offset = 0; offset < bytes.size(); offset += kRecordBytes) {
    const unsigned char* r = data + offset;
    auto u16 = [r](int k) { return static_cast<float>(static_cast<uint16_t>(r[2 * k] | (r[2 * k + 1] << 8))); };
    addPoint(cloud, u16(0) * kScale + kOffset, u16(1) * kScale + kOffset, u16(2) * kScale + kOffset,
             static_cast<float>(r[6]));
  }
  return finishScan(std::move(cloud), file);
}

PointCloud readPointFile(const std::filesystem::path& file) {
  const std::string extension = file.extension().string();
  if (extension == ".pcd") return readPcdScan(file);
  if (extension == ".ply") return readPlyScan(file);
  if (extension == ".bin") return readKittiScan(file);
  throw InputError(file.string() + ": unknown point-file extension \"" + extension + "\" (expected .pcd, .ply, .bin)");
}

}  // namespace lightloc::data
