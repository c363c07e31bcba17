// Fuzz target: the text pose files. Each input is read as KITTI poses, a TUM trajectory, KITTI
// times.txt and calib.txt, and as the CSV tracks of the Oxford (gps/ins.csv) and NCLT
// (groundtruth_<date>.csv) readers, which are reached through their sequences.
#include "lightloc/data/pose_io.h"
#include "lightloc/data/sequence.h"
#include "tests/fuzz/pose_check.h"

#include <cstdint>

namespace {

namespace d = lightloc::data;
using lightloc::fuzz::checkPose;
using lightloc::fuzz::expectInputError;
using lightloc::fuzz::fail;

// A sequence folder with one scan for each CSV reader; the input becomes its poses.txt.
const std::filesystem::path& sequenceDir() {
  static const std::filesystem::path dir = [] {
    const uint8_t scan[16] = {};  // one point at the origin (KITTI layout; NCLT reads two raw records)
    lightloc::fuzz::writeScratchFile("seq/velodyne_left/1000000.bin", scan, sizeof scan);
    lightloc::fuzz::writeScratchFile("seq/velodyne_sync/1000000.bin", scan, sizeof scan);
    return lightloc::fuzz::scratchDir() / "seq";
  }();
  return dir;
}

// Opens the sequence of `format` with the input as its pose track and checks its frames.
void openTrack(const std::string& format, const nlohmann::json& options) {
  d::SequenceSpec spec;
  spec.name = format;
  spec.path = sequenceDir();
  spec.format = format;
  spec.options = options;
  expectInputError([&] {
    const d::Sequence sequence = d::openSequence(spec);
    for (const auto& frame : sequence.frames()) checkPose(frame.sensor_to_world, format + " track");
  });
}

void checkIncreasing(const std::vector<double>& times, const char* reader) {
  for (size_t i = 1; i < times.size(); ++i) {
    if (!(times[i] > times[i - 1])) fail(std::string(reader) + ": times not strictly increasing");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = lightloc::fuzz::writeScratchFile("seq/poses.txt", data, size);
  (void)sequenceDir();
  expectInputError([&] {
    for (const auto& pose : d::readKittiPoses(file)) checkPose(pose, "readKittiPoses");
  });
  expectInputError([&] {
    std::vector<double> times;
    for (const auto& stamped : d::readTumPoses(file)) {
      checkPose(stamped.pose, "readTumPoses");
      times.push_back(stamped.timestamp);
    }
    checkIncreasing(times, "readTumPoses");
  });
  expectInputError([&] { checkIncreasing(d::readTimes(file), "readTimes"); });
  expectInputError([&] { checkPose(d::readKittiCalibTr(file), "readKittiCalibTr"); });
  openTrack("oxford", {{"poses", "ins"}, {"ins", "poses.txt"}, {"unposed_frames", "drop"}});
  openTrack("nclt", {{"poses", "groundtruth"}, {"groundtruth", "poses.txt"}, {"unposed_frames", "drop"}});
  return 0;
}
