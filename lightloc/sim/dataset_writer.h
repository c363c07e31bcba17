// Writes a simulated survey as a KITTI-layout dataset with its manifest:
//   <out>/<drive>/velodyne/%06d.bin  float32 x, y, z, intensity per point, sensor frame
//   <out>/<drive>/poses.txt          3x4 row-major sensor-to-world per frame, route frame, double
//   <out>/<drive>/times.txt          seconds since the drive's first frame
//   <out>/manifest.json              train/test drives by role, sensor name, voxel size 0.25
//   <out>/simulation.json            how the data was made (scene, seed, sensor, world origin,
//                                    frames and covered stations per drive, warnings)
#pragma once

#include "lightloc/sim/simulation.h"

#include <filesystem>
#include <functional>
#include <string>

namespace lightloc::data::sim {

// Reported after every written frame.
struct SurveyProgress {
  std::string drive;
  size_t frames_done = 0, frames_total = 0;  // over all drives
  double elapsed_s = 0.0;                    // since the first scan started
};

struct SurveySummary {
  size_t frames = 0;
  size_t points = 0;
  double scan_seconds = 0.0;   // ray casting only
  double loop_seconds = 0.0;   // the frame loops: scans and file output, BVH builds excluded
  double total_seconds = 0.0;  // everything, BVH builds included
  std::filesystem::path manifest;
  // Frames per second of the frame loops.
  double framesPerSecond() const { return loop_seconds > 0.0 ? frames / loop_seconds : 0.0; }
};

using ProgressCallback = std::function<void(const SurveyProgress&)>;

// Scans every planned frame of every drive and writes the dataset under `out` (created if
// needed; existing files of the same names are replaced atomically). `progress` may be empty.
SurveySummary writeKittiDataset(const Simulation& simulation, const std::filesystem::path& out,
                                const ProgressCallback& progress);

}  // namespace lightloc::data::sim
