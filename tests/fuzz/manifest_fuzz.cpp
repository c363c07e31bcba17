// Fuzz target: the dataset manifest (JSON), read, written back and read again.
#include "lightloc/data/manifest.h"
#include "tests/fuzz/fuzz_support.h"

#include <string>

namespace {

using lightloc::data::Manifest;
using lightloc::data::SequenceSpec;

// What a written manifest must give back: the same sequences, named and ranged alike.
void checkSameSequences(const std::vector<SequenceSpec>& a, const std::vector<SequenceSpec>& b) {
  if (a.size() != b.size()) lightloc::fuzz::fail("manifest round trip changed the number of sequences");
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].format != b[i].format || a[i].first_frame != b[i].first_frame ||
        a[i].last_frame != b[i].last_frame || a[i].options != b[i].options) {
      lightloc::fuzz::fail("manifest round trip changed sequence " + std::to_string(i) + " (" + a[i].name + ")");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = lightloc::fuzz::writeScratchFile("manifest.json", data, size);
  lightloc::fuzz::expectInputError([&] {
    const Manifest m = lightloc::data::readManifest(file);
    if (m.train.empty() && m.test.empty()) lightloc::fuzz::fail("a manifest without sequences was accepted");
    if (!(m.voxel_size > 0.0)) lightloc::fuzz::fail("a manifest with voxel_size <= 0 was accepted");
    // The writer refuses what the reader accepts only with an InputError (an empty name).
    const auto copy = lightloc::fuzz::scratchDir() / "copy.json";
    lightloc::data::writeManifest(m, copy);
    const Manifest again = lightloc::data::readManifest(copy);
    checkSameSequences(m.train, again.train);
    checkSameSequences(m.test, again.test);
  });
  return 0;
}
