// Fuzz target: PLY point files (ascii, binary little- and big-endian), directly and through the dispatch.
#include "lightloc/data/scan_files.h"
#include "tests/fuzz/scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = lightloc::fuzz::writeScratchFile("scan.ply", data, size);
  lightloc::fuzz::expectInputError([&] {
    const auto cloud = lightloc::data::readPlyScan(file);
    lightloc::fuzz::checkCloud(cloud, "readPlyScan");
    if (lightloc::data::readPointFile(file).points != cloud.points) lightloc::fuzz::fail("readPointFile differs");
  });
  return 0;
}
