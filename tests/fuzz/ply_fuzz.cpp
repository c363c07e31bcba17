// Fuzz target: PLY point files (ascii, binary little- and big-endian), directly and through the dispatch.
#include "tests/fuzz/scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  lightloc::fuzz::checkPointFileInput("scan.ply", data, size, lightloc::data::readPlyScan, "readPlyScan");
  return 0;
}
