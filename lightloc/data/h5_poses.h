// The LightLoc/SGLoc ground-truth .h5 files: datasets `valid_timestamps` (int64 [N], microseconds)
// and `poses` ([N, 12]), read with the HDF5 C API.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <vector>

namespace lightloc::data {

// How the 12 numbers of a `poses` row are laid out.
enum class H5PoseLayout {
  kRowMajor3x4,             // Oxford velodyne_left_False.h5, NCLT: [R | t] row-major, float64
  kRotationThenTranslation  // QEOxford velodyne_left_calibrateFalse.h5: R row-major (9), then t (3), float32
};

// Timestamps and sensor-to-world poses of one .h5 file.
struct H5Poses {
  std::vector<int64_t> timestamps_us;
  std::vector<Eigen::Isometry3d> poses;
};

// Reads `file`; throws InputError naming the file and the dataset when one is missing, has the wrong
// shape or type, or holds a non-rotation. libhdf5 runs in a forked child process, so a file it
// crashes on (libhdf5 1.10.8 SEGVs on some corrupt heaps) is an InputError saying so, not the end
// of the caller. Serialised internally (libhdf5 is not thread-safe).
H5Poses readH5Poses(const std::filesystem::path& file, H5PoseLayout layout);

// The same reader in this process, with no isolation: only for the fuzz target, which needs the
// sanitizers and the coverage counters in the process that runs libhdf5.
H5Poses readH5PosesInProcess(const std::filesystem::path& file, H5PoseLayout layout);

}  // namespace lightloc::data
