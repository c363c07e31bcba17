// Fuzz target: the LightLoc/SGLoc ground-truth .h5 reader (HDF5 C API), in both row layouts.
// libhdf5 opens files by name, so each input is written to a scratch file first. Under libFuzzer
// the reader runs in this process (readH5PosesInProcess), since the sanitizers and the coverage
// counters see only this process; the replay calls the public reader, which runs libhdf5 in a
// child process, so it also replays libhdf5-crashes/ (inputs libhdf5 itself dies on).
#include "lightloc/data/h5_poses.h"
#include "tests/fuzz/pose_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace d = lightloc::data;
  const auto file = lightloc::fuzz::writeScratchFile("poses.h5", data, size);
  for (const auto layout : {d::H5PoseLayout::kRowMajor3x4, d::H5PoseLayout::kRotationThenTranslation}) {
    lightloc::fuzz::expectInputError([&] {
#ifdef LIGHTLOC_FUZZ_REPLAY
      const d::H5Poses gt = d::readH5Poses(file, layout);
#else
      const d::H5Poses gt = d::readH5PosesInProcess(file, layout);
#endif
      if (gt.poses.empty() || gt.poses.size() != gt.timestamps_us.size()) {
        lightloc::fuzz::fail("readH5Poses: no poses, or not one per timestamp");
      }
      for (size_t i = 0; i < gt.poses.size(); ++i) {
        lightloc::fuzz::checkPose(gt.poses[i], "readH5Poses");
        if (i > 0 && gt.timestamps_us[i] <= gt.timestamps_us[i - 1]) lightloc::fuzz::fail("readH5Poses: times");
      }
    });
  }
  return 0;
}
