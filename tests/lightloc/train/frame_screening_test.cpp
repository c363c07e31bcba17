// Issue 18 item 2, training: one unreadable or unprocessable frame ended the whole run. Screening
// skips such frames (warning naming file and reason), recomputes the training mean over the rest,
// and refuses only when all frames or more than 10 % of them are bad.
#include "lightloc/train/training_set.h"

#include "base/error.h"
#include "lightloc/data/warnings.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <fstream>
#include <memory>

namespace lightloc::train {
namespace {

void writeText(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

// A generic sequence of `n` one-point PCD scans (frame i at x = i m) with TUM poses; frames in
// `garbage` are not PCD files, frames in `far` hold a point 900 m away.
data::Manifest writeManifest(const std::filesystem::path& dir, size_t n, const std::vector<size_t>& garbage,
                             const std::vector<size_t>& far = {}) {
  std::string tum;
  for (size_t i = 0; i < n; ++i) {
    const auto scan = dir / "scans" / ("scan" + std::to_string(100 + i) + ".pcd");
    const bool bad = std::find(garbage.begin(), garbage.end(), i) != garbage.end();
    const bool is_far = std::find(far.begin(), far.end(), i) != far.end();
    writeText(scan, bad ? std::string("not a point file\n")
                        : "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 0\n" +
                              std::string(is_far ? "900 0 0\n" : "3 0 1\n"));
    tum += std::to_string(i) + " " + std::to_string(i) + " 0 0 0 0 0 1\n";
  }
  writeText(dir / "traj.tum", tum);
  data::Manifest m;
  m.name = "screening";
  m.file = dir / "manifest.json";
  data::SequenceSpec spec;
  spec.name = "g";
  spec.path = dir;
  spec.format = "generic";
  spec.options = {{"points", "scans"}, {"poses", "traj.tum"}, {"pose_format", "tum"}};
  m.train.push_back(spec);
  return m;
}

// Collects warnings while alive.
struct Warnings {
  std::shared_ptr<std::vector<std::string>> lines = std::make_shared<std::vector<std::string>>();
  data::WarningHandler previous;
  Warnings() {
    auto l = lines;
    previous = data::setWarningHandler([l](const std::string& m) { l->push_back(m); });
  }
  ~Warnings() { data::setWarningHandler(previous); }
};

TEST(FrameScreening, UnreadableFramesAreSkippedWithAWarningAndLeaveTheMean) {
  const auto dir = lightloc::test::makeTempDir();
  TrainingSet set = TrainingSet::fromManifest(writeManifest(dir, 20, {3, 17}));
  ASSERT_EQ(set.frames.size(), 20u);
  Warnings warnings;
  FrameScreeningLimits limits;
  set.skipUnusableFrames(limits, "train");
  ASSERT_EQ(set.skipped.size(), 2u);  // 10 %: still trained
  EXPECT_EQ(set.frames.size(), 18u);
  EXPECT_EQ(set.skipped[0].index, 3u);
  EXPECT_EQ(set.skipped[0].file.filename(), "scan103.pcd");
  EXPECT_EQ(set.skipped[1].file.filename(), "scan117.pcd");
  for (const TrainingFrame& f : set.frames) EXPECT_TRUE(f.index != 3 && f.index != 17);
  // Mean of 0..19 without 3 and 17: (190 - 20) / 18.
  EXPECT_NEAR(set.mean.x(), 170.0 / 18.0, 1e-12);
  ASSERT_EQ(warnings.lines->size(), 2u);
  EXPECT_NE((*warnings.lines)[0].find("scan103.pcd"), std::string::npos) << (*warnings.lines)[0];
  EXPECT_NE((*warnings.lines)[0].find("skipping g frame 3"), std::string::npos) << (*warnings.lines)[0];
  const nlohmann::json log = skippedFramesJson(set.skipped);
  ASSERT_EQ(log.size(), 2u);
  EXPECT_NE(log[0]["file"].get<std::string>().find("scan103.pcd"), std::string::npos);
  EXPECT_FALSE(log[0]["reason"].get<std::string>().empty());
}

TEST(FrameScreening, PointsBeyondTheVoxelGridAreAReason) {
  const auto dir = lightloc::test::makeTempDir();
  TrainingSet set = TrainingSet::fromManifest(writeManifest(dir, 20, {}, {5}));
  Warnings warnings;
  FrameScreeningLimits limits;
  limits.voxel_size = 0.01f;  // 327 m of packable reach: the 900 m point is beyond it
  set.skipUnusableFrames(limits, "train");
  ASSERT_EQ(set.skipped.size(), 1u);
  EXPECT_EQ(set.skipped[0].index, 5u);
  EXPECT_NE(set.skipped[0].reason.find("packable range"), std::string::npos) << set.skipped[0].reason;
  limits.voxel_size = 0.5f;
  TrainingSet coarse = TrainingSet::fromManifest(writeManifest(dir, 20, {}, {5}));
  coarse.skipUnusableFrames(limits, "train");
  EXPECT_TRUE(coarse.skipped.empty());
}

TEST(FrameScreening, TooManyOrAllBadFramesRefuseTheRun) {
  const auto dir = lightloc::test::makeTempDir();
  Warnings warnings;
  TrainingSet some = TrainingSet::fromManifest(writeManifest(dir / "a", 20, {1, 2, 3}));
  try {
    some.skipUnusableFrames({}, "m.json: train");
    FAIL() << "3 of 20 bad frames were accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("m.json: train: 3 of 20 training frames cannot be used (more than 10 %)"), std::string::npos) << m;
    EXPECT_NE(m.find("scan101.pcd"), std::string::npos) << m;
  }
  std::vector<size_t> every(4);
  for (size_t i = 0; i < every.size(); ++i) every[i] = i;
  TrainingSet all = TrainingSet::fromManifest(writeManifest(dir / "b", 4, every));
  try {
    all.skipUnusableFrames({}, "train");
    FAIL() << "a set of bad frames was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("4 of 4 training frames cannot be used (all of them)"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace lightloc::train
