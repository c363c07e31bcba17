// The one sequence model every dataset reader produces: frames with timestamp, sensor-to-world
// pose (double) and point file, whose points are loaded lazily on request.
#pragma once

#include "lightloc/data/manifest.h"
#include "lightloc/data/point_cloud.h"

#include <Eigen/Geometry>

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace lightloc::data {

// One scan of a sequence. p_world = sensor_to_world * p_sensor (the sensor frame as stored in the file).
struct FrameInfo {
  double timestamp = 0.0;  // seconds (UNIX time for Oxford/NCLT/nuScenes, as given for KITTI/generic)
  Eigen::Isometry3d sensor_to_world = Eigen::Isometry3d::Identity();
  std::filesystem::path file;  // the frame's point file
};

// Reads one frame's points; must be callable from several threads at once (no shared mutable state).
using PointLoader = std::function<PointCloud(const FrameInfo& frame)>;

// One traversal. Copyable (frames are plain metadata, the loader is stateless); the factory
// openSequence() returns it by value and loadPoints() calls the reader's loader callback.
class Sequence {
 public:
  // Takes frames with strictly increasing timestamps; throws InputError naming the sequence otherwise.
  Sequence(std::string name, std::vector<FrameInfo> frames, PointLoader loader);

  // The sequence's name (from the manifest).
  const std::string& name() const { return name_; }
  // Number of frames.
  size_t size() const { return frames_.size(); }
  // Frame i (0-based); throws lightloc::Error when out of range.
  const FrameInfo& frame(size_t i) const;
  // All frames in time order.
  const std::vector<FrameInfo>& frames() const { return frames_; }
  // Reads frame i's points from disk (thread-safe: const and stateless); throws InputError naming the file.
  PointCloud loadPoints(size_t i) const;

  // Last minus first timestamp, in seconds.
  double duration() const;
  // Sum of the distances between consecutive sensor positions, in metres.
  double pathLength() const;
  // The frames first..last (inclusive) as a new sequence sharing the loader; throws InputError when out of range.
  Sequence slice(size_t first, size_t last) const;

 private:
  std::string name_;
  std::vector<FrameInfo> frames_;
  PointLoader loader_;
};

// Opens the sequence `spec` describes with the reader for spec.format (see docs/data.md), then keeps
// spec.first_frame..spec.last_frame. Throws InputError naming the file and field for bad input.
// Not thread-safe itself (HDF5 is serialised); the returned Sequence is.
Sequence openSequence(const SequenceSpec& spec);

// Opens every sequence of a manifest's list, in order.
std::vector<Sequence> openSequences(const std::vector<SequenceSpec>& specs);

}  // namespace lightloc::data
