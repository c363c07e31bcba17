// Fuzz target: PCD v0.7 point files (ascii and binary), directly and through the extension dispatch.
#include "lightloc/data/scan_files.h"
#include "tests/fuzz/scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = lightloc::fuzz::writeScratchFile("scan.pcd", data, size);
  lightloc::fuzz::expectInputError([&] {
    const auto cloud = lightloc::data::readPcdScan(file);
    lightloc::fuzz::checkCloud(cloud, "readPcdScan");
    // The dispatch must read the same file to the same points.
    if (lightloc::data::readPointFile(file).points != cloud.points) lightloc::fuzz::fail("readPointFile differs");
  });
  return 0;
}
