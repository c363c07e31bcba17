// The three evaluation figures: structure and one mark per frame.
#include "lightloc/localize/eval_plots.h"
#include "tests/lightloc/localize/svg_checks.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::localize {
namespace {

using test::countOccurrences;
using test::polylinePointCounts;
using test::readText;
using test::xmlStructureProblem;

MetricsAccumulator circuit(const std::string& sequence, int frames, double wobble, MetricsAccumulator accumulator) {
  for (int i = 0; i < frames; ++i) {
    Eigen::Isometry3d ground_truth = Eigen::Isometry3d::Identity();
    ground_truth.translation() = Eigen::Vector3d(619000 + 100 * std::cos(i * 0.1), 5735000 + 60 * std::sin(i * 0.1), 0);
    Eigen::Isometry3d predicted = ground_truth;
    predicted.translation().x() += wobble * std::sin(i * 0.7);
    predicted.rotate(Eigen::AngleAxisd(0.01 * (i % 5), Eigen::Vector3d::UnitZ()));
    accumulator.add(sequence, static_cast<std::size_t>(i), ground_truth, predicted);
  }
  return accumulator;
}

TEST(EvalPlots, TrajectoryShowsEveryFrameOverTheGroundTruth) {
  const MetricsAccumulator accumulator = circuit("seq", 63, 2.0, MetricsAccumulator{});
  const auto path = lightloc::test::makeTempDir() / "trajectory.svg";
  writeTrajectoryPlot(path, accumulator.sequences().at("seq"), "Trajectory seq");
  const std::string svg = readText(path);
  EXPECT_EQ(xmlStructureProblem(svg), "");
  EXPECT_EQ(countOccurrences(svg, "<circle"), 63u);
  EXPECT_EQ(polylinePointCounts(svg), std::vector<std::size_t>{63u});
  EXPECT_NE(svg.find("linearGradient"), std::string::npos);
  EXPECT_NE(svg.find(">position error (m)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">Trajectory seq</text>"), std::string::npos);
}

TEST(EvalPlots, ErrorOverFramesHasOneVertexPerFrame) {
  const MetricsAccumulator accumulator = circuit("seq", 40, 1.0, MetricsAccumulator{});
  const auto dir = lightloc::test::makeTempDir();
  writeErrorOverFramesPlot(dir / "position.svg", accumulator.sequences().at("seq"), ErrorKind::kPosition, "t");
  writeErrorOverFramesPlot(dir / "orientation.svg", accumulator.sequences().at("seq"), ErrorKind::kOrientation, "q");
  for (const char* name : {"position.svg", "orientation.svg"}) {
    const std::string svg = readText(dir / name);
    EXPECT_EQ(xmlStructureProblem(svg), "") << name;
    EXPECT_EQ(polylinePointCounts(svg), std::vector<std::size_t>{40u}) << name;
    EXPECT_NE(svg.find(">frame</text>"), std::string::npos);
  }
  EXPECT_NE(readText(dir / "orientation.svg").find(">orientation error (deg)</text>"), std::string::npos);
}

TEST(EvalPlots, CdfHasOneStepCurvePerSequence) {
  const MetricsAccumulator accumulator = circuit("b", 12, 3.0, circuit("a", 30, 1.0, MetricsAccumulator{}));
  const auto path = lightloc::test::makeTempDir() / "cdf.svg";
  writeErrorCdfPlot(path, accumulator.sequences(), ErrorKind::kPosition, "CDF");
  const std::string svg = readText(path);
  EXPECT_EQ(xmlStructureProblem(svg), "");
  EXPECT_EQ(polylinePointCounts(svg), (std::vector<std::size_t>{60u, 24u}));  // two vertices per step
  EXPECT_NE(svg.find(">share of frames</text>"), std::string::npos);
  EXPECT_NE(svg.find(">1.0</text>"), std::string::npos);  // the y axis ends at share 1
}

}  // namespace
}  // namespace lightloc::localize
