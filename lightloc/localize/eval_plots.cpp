// Trajectory, error-over-frames and error-CDF figures built on the generic SVG plot writer.
#include "lightloc/localize/eval_plots.h"

#include "lightloc/localize/svg_plot.h"

#include <algorithm>
#include <array>

namespace lightloc::localize {
namespace {

constexpr Rgb kGroundTruthGrey{120, 120, 120};
// Distinct line colours for the CDF curves (matplotlib's tab10 order).
constexpr std::array<Rgb, 6> kCurveColors{
    {{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189}, {140, 86, 75}}};

double errorValue(const FrameRecord& record, ErrorKind kind) {
  return kind == ErrorKind::kPosition ? record.error.position_m : record.error.orientation_deg;
}

std::string errorLabel(ErrorKind kind) {
  return kind == ErrorKind::kPosition ? "position error (m)" : "orientation error (deg)";
}

}  // namespace

void writeTrajectoryPlot(const std::filesystem::path& path, const std::vector<FrameRecord>& records,
                         const std::string& title) {
  PlotSeries ground_truth{.name = "ground truth", .style = SeriesStyle::kLine, .color = kGroundTruthGrey};
  PlotSeries predicted{.name = "prediction", .style = SeriesStyle::kScatter, .marker_radius = 2.0};
  double max_error = 0.0;
  for (const FrameRecord& record : records) {
    ground_truth.points.emplace_back(record.ground_truth_position.head<2>());
    predicted.points.emplace_back(record.predicted_position.head<2>());
    predicted.values.push_back(record.error.position_m);
    max_error = std::max(max_error, record.error.position_m);
  }
  PlotSpec plot{.title = title, .x_label = "x (m)", .y_label = "y (m)"};
  plot.series = {std::move(ground_truth), std::move(predicted)};
  plot.color_bar = ColorBar{.label = "position error (m)", .min = 0.0, .max = max_error > 0.0 ? max_error : 1.0};
  plot.equal_aspect = true;
  writeSvg(path, plot);
}

void writeErrorOverFramesPlot(const std::filesystem::path& path, const std::vector<FrameRecord>& records,
                              ErrorKind kind, const std::string& title) {
  PlotSeries series{.style = SeriesStyle::kLine, .line_width = 1.0};
  for (const FrameRecord& record : records) {
    series.points.emplace_back(static_cast<double>(record.frame), errorValue(record, kind));
  }
  PlotSpec plot{.title = title, .x_label = "frame", .y_label = errorLabel(kind)};
  plot.series = {std::move(series)};
  writeSvg(path, plot);
}

void writeErrorCdfPlot(const std::filesystem::path& path,
                       const std::map<std::string, std::vector<FrameRecord>>& sequences, ErrorKind kind,
                       const std::string& title) {
  PlotSpec plot{.title = title, .x_label = errorLabel(kind), .y_label = "share of frames"};
  plot.y_range = Eigen::Vector2d(0.0, 1.0);
  double max_error = 0.0;
  for (const auto& [name, records] : sequences) {
    if (records.empty()) continue;  // a sequence whose every frame failed has no curve
    std::vector<double> errors;
    for (const FrameRecord& record : records) errors.push_back(errorValue(record, kind));
    std::sort(errors.begin(), errors.end());
    PlotSeries curve{
        .name = name, .style = SeriesStyle::kLine, .color = kCurveColors[plot.series.size() % kCurveColors.size()]};
    // A step function: the share jumps to (i+1)/n at the i-th smallest error.
    double share = 0.0;
    for (std::size_t i = 0; i < errors.size(); ++i) {
      curve.points.emplace_back(errors[i], share);
      share = static_cast<double>(i + 1) / static_cast<double>(errors.size());
      curve.points.emplace_back(errors[i], share);
    }
    if (!errors.empty()) max_error = std::max(max_error, errors.back());
    plot.series.push_back(std::move(curve));
  }
  plot.x_range = Eigen::Vector2d(0.0, max_error > 0.0 ? max_error * 1.02 : 1.0);
  writeSvg(path, plot);
}

}  // namespace lightloc::localize
