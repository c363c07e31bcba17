// MetricsAccumulator: per-sequence and pooled statistics, JSON layout, atomic file output.
#include "lightloc/localize/metrics_accumulator.h"
#include "base/error.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <fstream>

namespace lightloc::localize {
namespace {

Eigen::Isometry3d at(double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

MetricsAccumulator twoSequences() {
  MetricsAccumulator accumulator;
  accumulator.add("2019-01-15", 0, at(0, 0, 0), at(1, 0, 0));    // 1 m
  accumulator.add("2019-01-15", 1, at(5, 0, 0), at(5, 3, 0));    // 3 m
  accumulator.add("2019-01-11", 0, at(0, 0, 0), at(0, 0, 0.2));  // 0.2 m
  return accumulator;
}

TEST(MetricsAccumulator, SummarisesPerSequenceAndPooled) {
  const MetricsAccumulator accumulator = twoSequences();
  EXPECT_EQ(accumulator.frameCount(), 3u);
  const MetricsSummary summary = accumulator.summary();
  ASSERT_EQ(summary.sequences.size(), 2u);
  EXPECT_DOUBLE_EQ(summary.sequences.at("2019-01-15").mean_position_m, 2.0);
  EXPECT_DOUBLE_EQ(summary.sequences.at("2019-01-11").median_position_m, 0.2);
  EXPECT_EQ(summary.overall.frames, 3u);
  EXPECT_DOUBLE_EQ(summary.overall.mean_position_m, 1.4);  // pooled over frames, not over sequences
  EXPECT_DOUBLE_EQ(summary.overall.median_position_m, 1.0);
  EXPECT_DOUBLE_EQ(summary.overall.position_within[0].fraction, 1.0 / 3.0);
}

TEST(MetricsAccumulator, CountsFailuresPerSequenceAndOverall) {
  MetricsAccumulator accumulator = twoSequences();
  accumulator.addFailure("2019-01-15");
  accumulator.addFailure("only-failures");
  EXPECT_EQ(accumulator.frameCount(), 3u);
  EXPECT_EQ(accumulator.failureCount(), 2u);
  const MetricsSummary summary = accumulator.summary();
  EXPECT_EQ(summary.sequences.at("2019-01-15").failures, 1u);
  EXPECT_DOUBLE_EQ(summary.sequences.at("2019-01-15").position_within[1].fraction, 1.0 / 3.0);
  EXPECT_EQ(summary.sequences.at("only-failures").total(), 1u);
  EXPECT_EQ(summary.overall.total(), 5u);
  EXPECT_DOUBLE_EQ(summary.overall.position_within[0].fraction, 1.0 / 5.0);
  EXPECT_DOUBLE_EQ(summary.overall.mean_position_m, 1.4);  // unchanged: over the posed frames
}

TEST(MetricsAccumulator, KeepsRecordsForThePlots) {
  const MetricsAccumulator accumulator = twoSequences();
  const std::vector<FrameRecord>& records = accumulator.sequences().at("2019-01-15");
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[1].frame, 1u);
  EXPECT_EQ(records[1].predicted_position, Eigen::Vector3d(5, 3, 0));
  EXPECT_EQ(records[1].ground_truth_position, Eigen::Vector3d(5, 0, 0));
  EXPECT_DOUBLE_EQ(records[1].error.position_m, 3.0);
}

TEST(MetricsAccumulator, WritesTheSummaryJsonAtomically) {
  const auto dir = lightloc::test::makeTempDir();
  const auto path = dir / "summary.json";
  writeSummaryJson(path, twoSequences().summary());
  EXPECT_FALSE(std::filesystem::exists(dir / "summary.json.tmp"));
  std::ifstream in(path);
  const nlohmann::json json = nlohmann::json::parse(in);
  EXPECT_EQ(json.at("thresholds").at("position_m"), nlohmann::json({0.5, 1.0, 2.0}));
  EXPECT_EQ(json.at("thresholds").at("orientation_deg"), nlohmann::json({2.0, 5.0}));
  EXPECT_DOUBLE_EQ(json.at("overall").at("position_m").at("mean").get<double>(), 1.4);
  EXPECT_EQ(json.at("sequences").at("2019-01-15").at("frames"), 2);
  EXPECT_DOUBLE_EQ(json.at("sequences").at("2019-01-15").at("within_position_m").at(2).at("fraction").get<double>(),
                   0.5);
  EXPECT_DOUBLE_EQ(json.at("overall").at("orientation_deg").at("median").get<double>(), 0.0);
}

TEST(MetricsAccumulator, RejectsBadThresholdsUpFront) {
  EXPECT_THROW(MetricsAccumulator(MetricThresholds{{0.0}, {}}), InputError);
}

}  // namespace
}  // namespace lightloc::localize
