// The invariant every point reader's result must hold, checked by the scan, PCD and PLY targets.
#pragma once

#include "lightloc/data/point_cloud.h"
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

}  // namespace lightloc::fuzz
