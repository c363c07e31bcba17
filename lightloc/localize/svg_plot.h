// A tiny line / scatter plot writer producing plain SVG text (axes, ticks, labels, legend, colour
// bar); enough for evaluation figures without a plotting library.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::localize {

// An 8-bit sRGB colour.
struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

enum class SeriesStyle {
  kLine,     // one <polyline> through the points in order
  kScatter,  // one <circle> per point
};

// One data series. For a scatter series, `values` (empty or one per point) colours each point
// through the plot's colour bar instead of `color`.
struct PlotSeries {
  std::string name{};  // legend entry; empty = not in the legend
  SeriesStyle style = SeriesStyle::kLine;
  std::vector<Eigen::Vector2d> points{};
  Rgb color{31, 119, 180};
  std::vector<double> values{};
  double line_width = 1.5;
  double marker_radius = 2.5;
};

// A vertical viridis colour bar mapping [min, max] (values outside are clamped).
struct ColorBar {
  std::string label{};
  double min = 0.0;
  double max = 1.0;
};

// Everything one figure shows.
struct PlotSpec {
  std::string title{};
  std::string x_label{};
  std::string y_label{};
  std::vector<PlotSeries> series{};
  std::optional<ColorBar> color_bar{};
  std::optional<Eigen::Vector2d> x_range{};  // fixed [min, max]; otherwise fitted to the data
  std::optional<Eigen::Vector2d> y_range{};
  bool equal_aspect = false;  // one metre is as long on x as on y (trajectories)
  int width = 800;
  int height = 600;
};

// The viridis colour at t in [0, 1] (clamped), interpolated between 9 anchors of matplotlib's map.
Rgb viridis(double t);

// Round tick positions (steps of 1, 2 or 5 times a power of ten) inside [min, max], about `target` of them.
std::vector<double> niceTicks(double min, double max, int target = 6);

// The SVG document for `plot`. Throws InputError naming the plot and series when a point or a
// colour value is not finite or `values` does not match `points`.
std::string renderSvg(const PlotSpec& plot);

// renderSvg(plot) written to `path` through a temporary file and rename.
void writeSvg(const std::filesystem::path& path, const PlotSpec& plot);

}  // namespace lightloc::localize
