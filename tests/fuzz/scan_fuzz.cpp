// Fuzz target: the fixed-record binary scans (KITTI, Oxford, NCLT, nuScenes), all four on each input.
#include "lightloc/data/scan_files.h"
#include "tests/fuzz/scan_check.h"

namespace {

// Runs one reader and checks that it read one record per `record_bytes` of the file.
template <class Reader>
void readScan(Reader read, const std::filesystem::path& file, size_t size, size_t record_bytes, const char* name) {
  lightloc::fuzz::expectInputError([&] {
    const auto cloud = read(file);
    lightloc::fuzz::checkCloud(cloud, name);
    if (cloud.read() * record_bytes != size) lightloc::fuzz::fail(std::string(name) + ": record count wrong");
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace d = lightloc::data;
  const auto file = lightloc::fuzz::writeScratchFile("scan.bin", data, size);
  readScan(d::readKittiScan, file, size, 16, "readKittiScan");
  readScan(d::readOxfordScan, file, size, 16, "readOxfordScan");
  readScan(d::readNcltRawScan, file, size, 8, "readNcltRawScan");
  readScan(d::readNuscenesScan, file, size, 20, "readNuscenesScan");
  return 0;
}
