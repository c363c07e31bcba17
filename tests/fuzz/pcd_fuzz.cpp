// Fuzz target: PCD v0.7 point files (ascii and binary), directly and through the extension dispatch.
#include "tests/fuzz/scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  lightloc::fuzz::checkPointFileInput("scan.pcd", data, size, lightloc::data::readPcdScan, "readPcdScan");
  return 0;
}
