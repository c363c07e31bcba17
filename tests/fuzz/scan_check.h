// The invariant every point reader's result must hold, checked by the scan, PCD and PLY targets.
#pragma once

#include "lightloc/data/point_cloud.h"
#include "lightloc/data/scan_files.h"
#include "tests/fuzz/fuzz_support.h"

namespace lightloc::fuzz {

// Aborts unless `cloud` has a point and every point is finite and within kMaxPointCoordinate.
inline void checkCloud(const data::PointCloud& cloud, const char* reader) {
  if (cloud.points.empty()) fail(std::string(reader) + ": returned an empty scan");
  for (const auto& p : cloud.points) {
    if (!p.allFinite() || p.head<3>().cwiseAbs().maxCoeff() > data::kMaxPointCoordinate) {
      fail(std::string(reader) + ": returned a non-finite or far point");
    }
  }
}

// The body of the single-format point targets (PCD, PLY): writes the input to scratch file `name`,
// reads it with `read` (named `reader` in findings) and checks the cloud; the extension dispatch
// (readPointFile) must read the same file to the same points.
template <class Read>
void checkPointFileInput(const char* name, const uint8_t* data, size_t size, Read&& read, const char* reader) {
  const auto file = writeScratchFile(name, data, size);
  expectInputError([&] {
    const data::PointCloud cloud = read(file);
    checkCloud(cloud, reader);
    if (data::readPointFile(file).points != cloud.points) fail(std::string(reader) + ": readPointFile differs");
  });
}

}  // namespace lightloc::fuzz
