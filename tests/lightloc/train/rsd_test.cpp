// Tests of redundant sample downsampling (RSD): schedule, per-cluster selections, shuffles and
// the checkpoint state, on synthetic loss histories whose high-variance frames are known.
#include "lightloc/train/rsd.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "base/error.h"

namespace lightloc::train {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using Frames = std::vector<std::uint32_t>;

RsdConfig configWithEpochs(std::uint32_t epochs) {
  RsdConfig config;
  config.epochs = epochs;
  return config;
}

// Message of the InputError `call` throws, or "no InputError".
std::string inputErrorOf(const std::function<void()>& call) {
  try {
    call();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no InputError";
}

// A frame's median loss oscillates around 10 with amplitude amp[frame] (one amplitude per record
// window), so its variance over a window is 4/3 amp^2 and the ranking is known in advance.
struct LossHistory {
  std::vector<double> first_amp;
  std::vector<double> second_amp;
  std::uint32_t second_window_start = 0;

  double median(std::uint32_t epoch, std::uint32_t frame) const {
    const double amp = epoch < second_window_start ? first_amp[frame] : second_amp[frame];
    return 10.0 + (epoch % 2 == 0 ? -amp : amp);
  }
};

// Runs epochs [from, to), recording every visited frame except the (epoch, frame) pairs in
// `skipped`; returns each epoch's frame list, in order.
std::vector<Frames> runEpochs(RsdSampler& rsd, std::uint32_t from, std::uint32_t to, const LossHistory& history,
                              const std::set<std::pair<std::uint32_t, std::uint32_t>>& skipped = {}) {
  std::vector<Frames> epochs;
  for (std::uint32_t epoch = from; epoch < to; ++epoch) {
    epochs.push_back(rsd.beginEpoch(epoch));
    if (!rsd.recording(epoch)) continue;
    for (std::uint32_t frame : epochs.back()) {
      if (!skipped.count({epoch, frame})) rsd.record(epoch, frame, history.median(epoch, frame));
    }
  }
  return epochs;
}

Frames sorted(Frames frames) {
  std::sort(frames.begin(), frames.end());
  return frames;
}

Frames allFrames(std::uint32_t count) {
  Frames frames(count);
  for (std::uint32_t i = 0; i < count; ++i) frames[i] = i;
  return frames;
}

// 16 frames in four clusters of sizes 8, 4, 1 and 3, interleaved so that cluster members are
// not contiguous. Expected sets are worked out by hand in the comments of each test.
const std::vector<int> kClusters = {0, 1, 0, 3, 0, 1, 0, 2, 0, 3, 0, 1, 0, 3, 0, 1};
LossHistory handHistory() {
  LossHistory history;
  // Amplitudes of frames 0..15, in order.
  history.first_amp = {0, 4, 5, 1, 1, 0, 7, 0, 0, 0, 3, 2, 2, 0, 6, 9};
  history.second_amp = {0, 3, 0, 0, 8, 0, 1, 0, 0, 2, 5, 0, 6, 0, 2, 1};
  history.second_window_start = 13;
  return history;
}

TEST(RsdSchedule, MatchesTheReleasedTableForOxfordAndNclt) {
  const RsdSchedule oxford = rsdSchedule(configWithEpochs(25));
  EXPECT_DOUBLE_EQ(oxford.keep_ratio, 0.75);
  EXPECT_EQ(oxford.first_window_start, 6u);
  EXPECT_EQ(oxford.window_length, 3u);
  EXPECT_EQ(oxford.second_window_start, 13u);
  EXPECT_EQ(oxford.stop_epoch, 21u);
  EXPECT_EQ(oxford.firstSelection(), 9u);
  EXPECT_EQ(oxford.secondSelection(), 16u);

  RsdConfig nclt_config = configWithEpochs(30);
  nclt_config.prune_ratio = 0.15;
  const RsdSchedule nclt = rsdSchedule(nclt_config);
  EXPECT_DOUBLE_EQ(nclt.keep_ratio, 0.85);
  EXPECT_EQ(nclt.first_window_start, 7u);
  EXPECT_EQ(nclt.window_length, 3u);
  EXPECT_EQ(nclt.second_window_start, 16u);
  EXPECT_EQ(nclt.stop_epoch, 25u);
}

TEST(RsdSchedule, ProductsThatAreMeantToBeIntegersRoundAsIntegers) {
  // 20 * (0.25 + 0.1 + 0.2) is 10.999999999999998 in doubles; the release floors it to 10.
  const RsdSchedule twenty = rsdSchedule(configWithEpochs(20));
  EXPECT_EQ(twenty.first_window_start, 5u);
  EXPECT_EQ(twenty.window_length, 2u);
  EXPECT_EQ(twenty.second_window_start, 11u);
  EXPECT_EQ(twenty.stop_epoch, 17u);
  const RsdSchedule forty = rsdSchedule(configWithEpochs(40));
  EXPECT_EQ(forty.first_window_start, 10u);
  EXPECT_EQ(forty.window_length, 4u);
  EXPECT_EQ(forty.second_window_start, 22u);
  EXPECT_EQ(forty.stop_epoch, 34u);
  // The smallest run the default ratios allow: the window reaches 2 epochs at E = 11.
  const RsdSchedule eleven = rsdSchedule(configWithEpochs(11));
  EXPECT_EQ(eleven.first_window_start, 2u);
  EXPECT_EQ(eleven.window_length, 2u);
  EXPECT_EQ(eleven.second_window_start, 6u);
  EXPECT_EQ(eleven.stop_epoch, 9u);

  RsdConfig clipped = configWithEpochs(25);
  clipped.prune_ratio = 0.95;
  EXPECT_DOUBLE_EQ(rsdSchedule(clipped).keep_ratio, 0.1);
  clipped.prune_ratio = 0.0;
  EXPECT_DOUBLE_EQ(rsdSchedule(clipped).keep_ratio, 1.0);
}

TEST(RsdSchedule, RejectsBadConfigsNamingTheField) {
  const auto error = [](const std::function<void(RsdConfig&)>& edit) {
    RsdConfig config = configWithEpochs(25);
    edit(config);
    return inputErrorOf([&] { validateRsdConfig(config); });
  };
  EXPECT_THAT(error([](RsdConfig& c) { c.epochs = 0; }), HasSubstr("epochs is 0"));
  EXPECT_THAT(error([](RsdConfig& c) { c.prune_ratio = -0.1; }), HasSubstr("prune_ratio is -0.1"));
  EXPECT_THAT(error([](RsdConfig& c) { c.prune_ratio = 1.5; }), HasSubstr("prune_ratio is 1.5"));
  EXPECT_THAT(error([](RsdConfig& c) { c.prune_ratio = std::nan(""); }), HasSubstr("prune_ratio"));
  EXPECT_THAT(error([](RsdConfig& c) { c.start_ratio = 1.0; }), HasSubstr("start_ratio is 1"));
  EXPECT_THAT(error([](RsdConfig& c) { c.window_ratio = 0.0; }), HasSubstr("window_ratio is 0"));
  EXPECT_THAT(error([](RsdConfig& c) { c.stop_ratio = 1.2; }), HasSubstr("stop_ratio is 1.2"));
  EXPECT_THAT(error([](RsdConfig& c) { c.start_ratio = 0.9; }), HasSubstr("start_ratio 0.9 must be below stop_ratio"));
  EXPECT_THAT(error([](RsdConfig& c) { c.epochs = 10; }), HasSubstr("record window of 1 epoch"));
  EXPECT_THAT(error([](RsdConfig& c) { c.window_ratio = 0.35; }), HasSubstr("the record windows overlap"));
  // stop 0.5: second window [9, 12) ends at the stop epoch 12, so stage 2 would never train.
  EXPECT_THAT(error([](RsdConfig& c) { c.stop_ratio = 0.5; }), HasSubstr("does not end before the stop epoch 12"));
  EXPECT_EQ(error([](RsdConfig&) {}), "no InputError");

  // Disabled, the windows need not fit, but the values must still be in range.
  RsdConfig off = configWithEpochs(3);
  off.enabled = false;
  EXPECT_EQ(rsdSchedule(off).window_length, 0u);
  off.stop_ratio = -1.0;
  EXPECT_THAT(inputErrorOf([&] { validateRsdConfig(off); }), HasSubstr("stop_ratio"));
}

TEST(RsdSampler, KeepsTheHighestVarianceFramesOfEachCluster) {
  const LossHistory history = handHistory();
  RsdSampler rsd(configWithEpochs(25), kClusters, 7);
  const std::vector<Frames> epochs = runEpochs(rsd, 0, 9, history);
  for (const Frames& frames : epochs) EXPECT_EQ(sorted(frames), allFrames(16));

  // Epoch 9 ranks the first window. Cluster 0 (8 frames) keeps 6: drops the constant 0 and 8.
  // Cluster 1 (4) keeps 3: drops 5. Cluster 2 (1 frame) keeps it. Cluster 3 (3) keeps 2: frame 3,
  // then 9 over 13 on the tie (both constant) by the lower index.
  const Frames first = {1, 2, 3, 4, 6, 7, 9, 10, 11, 12, 14, 15};
  EXPECT_EQ(sorted(rsd.beginEpoch(9)), first);
  EXPECT_EQ(rsd.keptFrames(), first);
  EXPECT_EQ(rsd.stage(), RsdStage::kFirstPruned);
  EXPECT_EQ(rsd.lastMessage(), "RSD: epoch 9 keeps 12 of 16 frames (stage 1)");
  for (std::uint32_t epoch = 10; epoch < 16; ++epoch) {
    const Frames frames = runEpochs(rsd, epoch, epoch + 1, history)[0];
    EXPECT_EQ(sorted(frames), first) << "epoch " << epoch;
    EXPECT_EQ(rsd.lastMessage(), "");
  }

  // Epoch 16 ranks the second window inside the first set. Cluster 0 {2,4,6,10,12,14} keeps 4:
  // 4, 12, 10, 14. Cluster 1 {1,11,15} keeps 2: 1, 15. Cluster 2 keeps 7. Cluster 3 {3,9} keeps 9.
  const Frames second = {1, 4, 7, 9, 10, 12, 14, 15};
  EXPECT_EQ(sorted(rsd.beginEpoch(16)), second);
  EXPECT_EQ(rsd.stage(), RsdStage::kSecondPruned);
  EXPECT_EQ(rsd.lastMessage(), "RSD: epoch 16 keeps 8 of 16 frames (stage 2, from 12)");
  for (std::uint32_t epoch = 17; epoch < 21; ++epoch) EXPECT_EQ(sorted(rsd.beginEpoch(epoch)), second);

  EXPECT_EQ(sorted(rsd.beginEpoch(21)), allFrames(16));
  EXPECT_EQ(rsd.stage(), RsdStage::kFull);
  EXPECT_EQ(rsd.lastMessage(), "RSD: epoch 21 returns to all 16 frames");
  for (std::uint32_t epoch = 22; epoch < 25; ++epoch) EXPECT_EQ(sorted(rsd.beginEpoch(epoch)), allFrames(16));
}

TEST(RsdSampler, ReleasedSecondStageTakesSubsetPositionsForFrames) {
  RsdConfig config = configWithEpochs(25);
  config.second_stage = RsdSecondStage::kReleased;
  RsdSampler rsd(config, kClusters, 7);
  const std::vector<Frames> epochs = runEpochs(rsd, 0, 17, handHistory());
  // Same first set as the intended algorithm: its candidates are all frames, positions == frames.
  EXPECT_EQ(sorted(epochs[9]), (Frames{1, 2, 3, 4, 6, 7, 9, 10, 11, 12, 14, 15}));
  // The intended second set {1,4,7,9,10,12,14,15} sits at positions {0,3,5,6,7,9,10,11} of the
  // first set; the release trains those positions as frames.
  EXPECT_EQ(sorted(epochs[16]), (Frames{0, 3, 5, 6, 7, 9, 10, 11}));
}

TEST(RsdSampler, StratifiesEveryClusterByVariance) {
  // Clusters of 100, 37 and 5 frames, shuffled over the frame indices, random amplitudes.
  std::vector<int> clusters;
  for (const auto& [label, size] : std::vector<std::pair<int, int>>{{4, 100}, {0, 37}, {9, 5}}) {
    clusters.insert(clusters.end(), size, label);
  }
  std::mt19937_64 rng(3);
  std::shuffle(clusters.begin(), clusters.end(), rng);
  std::uniform_real_distribution<double> amplitude(0.0, 5.0);
  LossHistory history;
  for (std::size_t i = 0; i < clusters.size(); ++i) {
    history.first_amp.push_back(amplitude(rng));
    history.second_amp.push_back(amplitude(rng));
  }
  history.second_window_start = 13;
  RsdSampler rsd(configWithEpochs(25), clusters, 11);
  const std::vector<Frames> epochs = runEpochs(rsd, 0, 17, history);

  // Per cluster: the kept count and that no dropped frame out-varies a kept one.
  const auto check = [&](const Frames& candidates, const Frames& kept, const std::vector<double>& amp,
                         const std::map<int, std::size_t>& expected_counts) {
    std::map<int, std::size_t> counts;
    for (std::uint32_t frame : kept) ++counts[clusters[frame]];
    EXPECT_EQ(counts, expected_counts);
    const std::set<std::uint32_t> kept_set(kept.begin(), kept.end());
    for (std::uint32_t dropped : candidates) {
      if (kept_set.count(dropped)) continue;
      for (std::uint32_t frame : kept) {
        if (clusters[frame] == clusters[dropped]) {
          EXPECT_GT(amp[frame], amp[dropped]);
        }
      }
    }
  };
  const Frames first = sorted(epochs[9]);
  check(allFrames(142), first, history.first_amp, {{4, 75}, {0, 27}, {9, 3}});
  check(first, sorted(epochs[16]), history.second_amp, {{4, 56}, {0, 20}, {9, 2}});
}

TEST(RsdSampler, KeepsAndCountsFramesWithoutAFullLossWindow) {
  // Frames 0 and 8 (constant, the ones cluster 0 would drop) miss epoch 7's record.
  RsdSampler rsd(configWithEpochs(25), kClusters, 7);
  runEpochs(rsd, 0, 9, handHistory(), {{7, 0}, {7, 8}});
  const Frames kept = sorted(rsd.beginEpoch(9));
  EXPECT_EQ(kept, (Frames{0, 1, 2, 3, 4, 6, 7, 8, 9, 10, 11, 12, 14, 15}));
  EXPECT_EQ(rsd.lastMessage(),
            "RSD: epoch 9 keeps 14 of 16 frames (stage 1; 2 without a full loss window kept unranked)");
}

TEST(RsdSampler, ShufflesDependOnlyOnSeedAndEpoch) {
  RsdSampler a(configWithEpochs(25), std::vector<int>(200, 0), 42);
  RsdSampler b(configWithEpochs(25), std::vector<int>(200, 0), 42);
  RsdSampler other_seed(configWithEpochs(25), std::vector<int>(200, 0), 43);
  const Frames a0 = a.beginEpoch(0);
  EXPECT_EQ(a0, b.beginEpoch(0));
  EXPECT_NE(a0, other_seed.beginEpoch(0));
  EXPECT_NE(a0, allFrames(200));
  EXPECT_EQ(sorted(a0), allFrames(200));
  EXPECT_NE(a.beginEpoch(1), a0);
  // Re-beginning an epoch (a resume from a mid-epoch state) repeats its order.
  const Frames a1 = a.beginEpoch(1);
  EXPECT_EQ(a.beginEpoch(1), a1);
}

TEST(RsdSampler, RestoreMidTrainingRepeatsTheRemainingEpochs) {
  const LossHistory history = handHistory();
  RsdSampler reference(configWithEpochs(25), kClusters, 5);
  const std::vector<Frames> expected = runEpochs(reference, 0, 25, history);

  // Crash in epoch 14 (inside the second record window) after half of its frames were recorded.
  RsdSampler crashed(configWithEpochs(25), kClusters, 5);
  runEpochs(crashed, 0, 14, history);
  const Frames partial = crashed.beginEpoch(14);
  for (std::size_t i = 0; i < partial.size() / 2; ++i) crashed.record(14, partial[i], history.median(14, partial[i]));
  const std::string saved = crashed.state().dump();

  RsdSampler resumed(configWithEpochs(25), kClusters, 5);
  resumed.restore(nlohmann::json::parse(saved), "ckpt/rsd.json");
  EXPECT_EQ(resumed.stage(), RsdStage::kFirstPruned);
  EXPECT_EQ(resumed.keptFrames(), crashed.keptFrames());
  const std::vector<Frames> rest = runEpochs(resumed, 14, 25, history);
  for (std::uint32_t epoch = 14; epoch < 25; ++epoch) EXPECT_EQ(rest[epoch - 14], expected[epoch]) << "epoch " << epoch;
  EXPECT_EQ(resumed.state(), reference.state());

  // A state saved between epochs (before the first selection) resumes with the next epoch.
  RsdSampler early(configWithEpochs(25), kClusters, 5);
  runEpochs(early, 0, 9, history);
  RsdSampler early_resumed(configWithEpochs(25), kClusters, 5);
  early_resumed.restore(nlohmann::json::parse(early.state().dump()));
  const std::vector<Frames> early_rest = runEpochs(early_resumed, 9, 25, history);
  for (std::uint32_t epoch = 9; epoch < 25; ++epoch) EXPECT_EQ(early_rest[epoch - 9], expected[epoch]);
}

TEST(RsdSampler, RestoreRejectsAStateFromAnotherRun) {
  RsdSampler source(configWithEpochs(25), kClusters, 5);
  runEpochs(source, 0, 10, handHistory());
  const nlohmann::json state = source.state();
  const auto error = [&](const std::function<void(nlohmann::json&)>& edit, const RsdConfig& config,
                         std::vector<int> clusters, std::uint64_t seed) {
    nlohmann::json edited = state;
    edit(edited);
    RsdSampler target(config, std::move(clusters), seed);
    const nlohmann::json before = target.state();
    const std::string message = inputErrorOf([&] { target.restore(edited, "ckpt/rsd.json"); });
    if (message != "no InputError") {
      EXPECT_EQ(target.state(), before) << "a refused restore changed the sampler";
    }
    return message;
  };
  const auto keep = [](nlohmann::json&) {};
  const RsdConfig same = configWithEpochs(25);
  EXPECT_EQ(error(keep, same, kClusters, 5), "no InputError");

  std::vector<int> more_frames = kClusters;
  more_frames.push_back(0);
  EXPECT_THAT(error(keep, same, more_frames, 5),
              HasSubstr("ckpt/rsd.json: field 'frame_clusters' must be an array of 17"));
  std::vector<int> relabelled = kClusters;
  relabelled[4] = 2;
  EXPECT_THAT(error(keep, same, relabelled, 5), HasSubstr("field 'frame_clusters[4]' is 0 in the state but 2"));
  RsdConfig other_prune = same;
  other_prune.prune_ratio = 0.15;
  EXPECT_THAT(error(keep, other_prune, kClusters, 5), HasSubstr("field 'config.prune_ratio'"));
  RsdConfig released = same;
  released.second_stage = RsdSecondStage::kReleased;
  EXPECT_THAT(error(keep, released, kClusters, 5), HasSubstr("field 'config.second_stage'"));
  EXPECT_THAT(error(keep, same, kClusters, 6), HasSubstr("field 'seed' is 5 in the state but 6"));
  EXPECT_THAT(error([](nlohmann::json& j) { j["version"] = 2; }, same, kClusters, 5), HasSubstr("field 'version'"));
  EXPECT_THAT(error([](nlohmann::json& j) { j.erase("windows"); }, same, kClusters, 5),
              HasSubstr("field 'windows' is missing"));
  EXPECT_THAT(error([](nlohmann::json& j) { j["current_epoch"] = 25; }, same, kClusters, 5),
              HasSubstr("field 'current_epoch' is 25"));
  EXPECT_THAT(error([](nlohmann::json& j) { j["windows"][0][1][3] = "x"; }, same, kClusters, 5),
              HasSubstr("field 'windows[0][1][3]'"));
  EXPECT_THAT(error([](nlohmann::json& j) { j["first_kept"][0] = 0; }, same, kClusters, 5),
              HasSubstr("field 'first_kept' does not match the selection"));
  EXPECT_THAT(error([](nlohmann::json& j) { j["first_kept"] = nullptr; }, same, kClusters, 5),
              HasSubstr("field 'first_kept' is null but current_epoch is 9"));
}

TEST(RsdSampler, WeightsCompoundPerSelectionOnlyWhenReweighting) {
  RsdConfig config = configWithEpochs(25);
  config.reweight = true;
  RsdSampler rsd(config, kClusters, 1);
  const LossHistory history = handHistory();
  runEpochs(rsd, 0, 9, history);
  EXPECT_DOUBLE_EQ(rsd.weight(0), 1.0);  // Epoch 8 is a full epoch.
  runEpochs(rsd, 9, 10, history);
  EXPECT_DOUBLE_EQ(rsd.weight(1), 1.0 / 0.75);
  EXPECT_THROW(rsd.weight(0), Error);  // Frame 0 is not trained in stage 1.
  runEpochs(rsd, 10, 17, history);
  EXPECT_DOUBLE_EQ(rsd.weight(1), 1.0 / (0.75 * 0.75));
  runEpochs(rsd, 17, 22, history);
  EXPECT_DOUBLE_EQ(rsd.weight(0), 1.0);

  RsdSampler plain(configWithEpochs(25), kClusters, 1);
  runEpochs(plain, 0, 17, history);
  EXPECT_DOUBLE_EQ(plain.weight(1), 1.0);
}

TEST(RsdSampler, DisabledVisitsAllFramesAndRecordsNothing) {
  RsdConfig config = configWithEpochs(4);
  config.enabled = false;
  RsdSampler rsd(config, kClusters, 9);
  for (std::uint32_t epoch = 0; epoch < 4; ++epoch) {
    EXPECT_EQ(sorted(rsd.beginEpoch(epoch)), allFrames(16));
    EXPECT_FALSE(rsd.recording(epoch));
    EXPECT_EQ(rsd.stage(), RsdStage::kFull);
    EXPECT_EQ(rsd.lastMessage(), "");
    EXPECT_THROW(rsd.record(epoch, 0, 1.0), Error);
  }
  RsdSampler again(config, kClusters, 9);
  again.restore(rsd.state());
  EXPECT_EQ(again.state(), rsd.state());
}

TEST(RsdSampler, RejectsMisuseAndBadLabels) {
  EXPECT_THAT(inputErrorOf([] { RsdSampler(configWithEpochs(25), {}, 0); }), HasSubstr("frame_clusters is empty"));
  EXPECT_THAT(inputErrorOf([] { RsdSampler(configWithEpochs(25), {0, -1}, 0); }), HasSubstr("frame_clusters[1] is -1"));
  EXPECT_THAT(inputErrorOf([] { RsdSampler(configWithEpochs(10), {0}, 0); }), HasSubstr("window_ratio"));

  RsdSampler rsd(configWithEpochs(25), kClusters, 0);
  EXPECT_THROW(rsd.beginEpoch(1), Error);   // Epoch 0 first.
  EXPECT_THROW(rsd.beginEpoch(25), Error);  // Past the last epoch.
  runEpochs(rsd, 0, 6, handHistory());
  EXPECT_THROW(rsd.record(5, 0, 1.0), Error);  // Not a record epoch.
  const Frames six = rsd.beginEpoch(6);
  EXPECT_THROW(rsd.record(7, 0, 1.0), Error);   // Not the current epoch.
  EXPECT_THROW(rsd.record(6, 16, 1.0), Error);  // No such frame.
  EXPECT_THROW(rsd.record(6, 0, std::numeric_limits<double>::quiet_NaN()), Error);
  EXPECT_THROW(rsd.beginEpoch(8), Error);  // Skips epoch 7.
  for (std::uint32_t frame : six) rsd.record(6, frame, handHistory().median(6, frame));
  runEpochs(rsd, 7, 14, handHistory());
  EXPECT_THROW(rsd.record(13, 0, 1.0), Error);  // Frame 0 was pruned at epoch 9.
  EXPECT_THAT(rsd.keptFrames(), ElementsAre(1, 2, 3, 4, 6, 7, 9, 10, 11, 12, 14, 15));
}

}  // namespace
}  // namespace lightloc::train
