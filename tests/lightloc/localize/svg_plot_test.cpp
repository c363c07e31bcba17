// The generic SVG plot writer: structure, point counts, ticks, colours, input checks.
#include "lightloc/localize/svg_plot.h"
#include "base/error.h"
#include "tests/lightloc/localize/svg_checks.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::localize {
namespace {

using test::countOccurrences;
using test::polylinePointCounts;
using test::xmlStructureProblem;

PlotSpec lineAndScatter() {
  PlotSpec plot{.title = "errors <&> \"quoted\"", .x_label = "x (m)", .y_label = "y (m)"};
  PlotSeries line{.name = "line", .style = SeriesStyle::kLine};
  PlotSeries scatter{.name = "scatter", .style = SeriesStyle::kScatter};
  for (int i = 0; i < 17; ++i) {
    line.points.emplace_back(i, std::sin(i));
    scatter.points.emplace_back(i, std::cos(i));
    scatter.values.push_back(i * 0.1);
  }
  line.points.emplace_back(20, 0);  // 18 line points
  plot.series = {line, scatter};
  plot.color_bar = ColorBar{.label = "value", .min = 0.0, .max = 1.6};
  return plot;
}

TEST(SvgPlot, IsWellFormedAndHasOneMarkOrVertexPerPoint) {
  const std::string svg = renderSvg(lineAndScatter());
  EXPECT_EQ(xmlStructureProblem(svg), "");
  EXPECT_EQ(countOccurrences(svg, "<circle"), 17u);
  EXPECT_EQ(polylinePointCounts(svg), std::vector<std::size_t>{18u});
  EXPECT_NE(svg.find("errors &lt;&amp;&gt; &quot;quoted&quot;"), std::string::npos);  // title escaped
  EXPECT_NE(svg.find(">x (m)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">y (m)</text>"), std::string::npos);
  EXPECT_NE(svg.find("linearGradient"), std::string::npos);  // the colour bar
  EXPECT_NE(svg.find(">value</text>"), std::string::npos);
}

TEST(SvgPlot, ColoursScatterPointsThroughTheColourBar) {
  const std::string svg = renderSvg(lineAndScatter());
  // value 0 maps to the bottom of viridis, 1.6 (the maximum) to the top.
  EXPECT_NE(svg.find("fill=\"#440154\"/>"), std::string::npos);
  EXPECT_NE(svg.find("fill=\"#fde725\"/>"), std::string::npos);
}

TEST(SvgPlot, TicksAreRoundNumbers) {
  EXPECT_EQ(niceTicks(0.0, 10.0, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(niceTicks(-0.26, 0.74, 4), (std::vector<double>{-0.2, 0.0, 0.2, 0.4, 0.6}));
  const std::vector<double> utm = niceTicks(5735012.0, 5735987.0, 6);
  ASSERT_FALSE(utm.empty());
  EXPECT_EQ(utm.front(), 5735200.0);
  EXPECT_EQ(niceTicks(3.0, 3.0), std::vector<double>{3.0});
}

TEST(SvgPlot, ViridisEndsAndMiddle) {
  EXPECT_EQ(viridis(0.0).r, 68);
  EXPECT_EQ(viridis(-1.0).b, 84);  // clamped
  EXPECT_EQ(viridis(1.0).g, 231);
  EXPECT_EQ(viridis(0.5).r, 33);
  EXPECT_EQ(viridis(NAN).r, 68);
}

TEST(SvgPlot, RejectsNonFinitePointsAndMismatchedValues) {
  PlotSpec plot = lineAndScatter();
  plot.series[0].points[3].y() = NAN;
  try {
    renderSvg(plot);
    FAIL() << "NaN point accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("series 'line': point 3"), std::string::npos) << error.what();
  }
  plot = lineAndScatter();
  plot.series[1].values.pop_back();
  EXPECT_THROW(renderSvg(plot), InputError);
}

TEST(SvgPlot, HandlesEmptyAndFlatData) {
  PlotSpec plot{.title = "empty"};
  EXPECT_EQ(xmlStructureProblem(renderSvg(plot)), "");
  plot.series = {PlotSeries{.name = "flat", .points = {{2.0, 1.0}, {2.0, 1.0}}}};
  const std::string svg = renderSvg(plot);
  EXPECT_EQ(xmlStructureProblem(svg), "");
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg.find("inf"), std::string::npos);
}

TEST(SvgPlot, WritesThroughATemporaryFile) {
  const auto dir = lightloc::test::makeTempDir();
  writeSvg(dir / "plot.svg", lineAndScatter());
  EXPECT_TRUE(std::filesystem::exists(dir / "plot.svg"));
  EXPECT_FALSE(std::filesystem::exists(dir / "plot.svg.tmp"));
  EXPECT_EQ(test::readText(dir / "plot.svg"), renderSvg(lineAndScatter()));
  EXPECT_THROW(writeSvg(dir / "missing-dir" / "plot.svg", lineAndScatter()), Error);
}

}  // namespace
}  // namespace lightloc::localize
