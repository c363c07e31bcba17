// SVG rendering: data bounds, nice ticks, a clipped plot area, legend and viridis colour bar.
#include "lightloc/localize/svg_plot.h"

#include "base/atomic_file.h"
#include "base/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace lightloc::localize {
namespace {

constexpr double kMarginLeft = 95.0, kMarginRight = 30.0, kMarginTop = 50.0, kMarginBottom = 60.0;
constexpr double kColorBarSpace = 90.0;  // extra right margin: bar, its ticks and its label

std::string escapeXml(const std::string& text) {
  std::string escaped;
  for (char c : text) {
    switch (c) {
      case '&': escaped += "&amp;"; break;
      case '<': escaped += "&lt;"; break;
      case '>': escaped += "&gt;"; break;
      case '"': escaped += "&quot;"; break;
      default: escaped += c;
    }
  }
  return escaped;
}

std::string hex(Rgb c) {
  char buffer[8];
  std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x", c.r, c.g, c.b);
  return buffer;
}

std::string number(double v, int decimals = 2) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

// Decimals that show every tick of this step distinctly.
int tickDecimals(const std::vector<double>& ticks) {
  if (ticks.size() < 2) return 2;
  const double step = std::abs(ticks[1] - ticks[0]);
  return std::clamp(static_cast<int>(-std::floor(std::log10(step))), 0, 6);
}

// Data range of one axis with a small margin; a flat range is widened so the axis has length.
Eigen::Vector2d fittedRange(const PlotSpec& plot, int axis) {
  double lo = INFINITY, hi = -INFINITY;
  for (const PlotSeries& series : plot.series) {
    for (const Eigen::Vector2d& p : series.points) {
      lo = std::min(lo, p(axis));
      hi = std::max(hi, p(axis));
    }
  }
  if (!(lo <= hi)) return {0.0, 1.0};
  if (hi - lo < 1e-12 * std::max(1.0, std::abs(lo))) {
    const double pad = std::max(0.5, std::abs(lo) * 1e-3);
    return {lo - pad, hi + pad};
  }
  const double pad = 0.03 * (hi - lo);
  return {lo - pad, hi + pad};
}

void checkSeries(const PlotSpec& plot) {
  for (const PlotSeries& series : plot.series) {
    const std::string where = "plot '" + plot.title + "', series '" + series.name + "'";
    if (!series.values.empty() && series.values.size() != series.points.size()) {
      throw InputError(where + ": " + std::to_string(series.values.size()) + " colour values for " +
                       std::to_string(series.points.size()) + " points");
    }
    for (std::size_t i = 0; i < series.points.size(); ++i) {
      if (!series.points[i].allFinite()) throw InputError(where + ": point " + std::to_string(i) + " is not finite");
      if (!series.values.empty() && !std::isfinite(series.values[i])) {
        throw InputError(where + ": colour value " + std::to_string(i) + " is not finite");
      }
    }
  }
}

// Maps data coordinates to pixels inside the plot area.
struct Frame {
  double left, top, width, height;
  Eigen::Vector2d x_range, y_range;
  double px(double x) const { return left + (x - x_range(0)) / (x_range(1) - x_range(0)) * width; }
  double py(double y) const { return top + height - (y - y_range(0)) / (y_range(1) - y_range(0)) * height; }
};

// Widens one range so that both axes have the same data units per pixel.
void equalizeAspect(Frame& frame) {
  const double x_scale = (frame.x_range(1) - frame.x_range(0)) / frame.width;
  const double y_scale = (frame.y_range(1) - frame.y_range(0)) / frame.height;
  Eigen::Vector2d& widen = x_scale < y_scale ? frame.x_range : frame.y_range;
  const double target_span = std::max(x_scale, y_scale) * (x_scale < y_scale ? frame.width : frame.height);
  const double centre = 0.5 * (widen(0) + widen(1));
  widen = Eigen::Vector2d(centre - 0.5 * target_span, centre + 0.5 * target_span);
}

void drawAxes(std::ostringstream& svg, const Frame& f, const PlotSpec& plot) {
  svg << "<g font-family=\"sans-serif\" font-size=\"12\" fill=\"#222\">\n";
  const std::vector<double> x_ticks = niceTicks(f.x_range(0), f.x_range(1));
  const std::vector<double> y_ticks = niceTicks(f.y_range(0), f.y_range(1));
  const int x_decimals = tickDecimals(x_ticks), y_decimals = tickDecimals(y_ticks);
  for (double t : x_ticks) {
    const double x = f.px(t);
    svg << "<line x1=\"" << number(x) << "\" y1=\"" << number(f.top) << "\" x2=\"" << number(x) << "\" y2=\""
        << number(f.top + f.height) << "\" stroke=\"#e5e5e5\"/>\n";
    svg << "<line x1=\"" << number(x) << "\" y1=\"" << number(f.top + f.height) << "\" x2=\"" << number(x) << "\" y2=\""
        << number(f.top + f.height + 5) << "\" stroke=\"#222\"/>\n";
    svg << "<text x=\"" << number(x) << "\" y=\"" << number(f.top + f.height + 19) << "\" text-anchor=\"middle\">"
        << number(t, x_decimals) << "</text>\n";
  }
  for (double t : y_ticks) {
    const double y = f.py(t);
    svg << "<line x1=\"" << number(f.left) << "\" y1=\"" << number(y) << "\" x2=\"" << number(f.left + f.width)
        << "\" y2=\"" << number(y) << "\" stroke=\"#e5e5e5\"/>\n";
    svg << "<line x1=\"" << number(f.left - 5) << "\" y1=\"" << number(y) << "\" x2=\"" << number(f.left) << "\" y2=\""
        << number(y) << "\" stroke=\"#222\"/>\n";
    svg << "<text x=\"" << number(f.left - 8) << "\" y=\"" << number(y + 4) << "\" text-anchor=\"end\">"
        << number(t, y_decimals) << "</text>\n";
  }
  svg << "<rect x=\"" << number(f.left) << "\" y=\"" << number(f.top) << "\" width=\"" << number(f.width)
      << "\" height=\"" << number(f.height) << "\" fill=\"none\" stroke=\"#222\"/>\n";
  svg << "<text x=\"" << number(f.left + f.width / 2) << "\" y=\"" << number(f.top + f.height + 45)
      << "\" text-anchor=\"middle\" font-size=\"14\">" << escapeXml(plot.x_label) << "</text>\n";
  const double y_label_x = f.left - 78, y_label_y = f.top + f.height / 2;
  svg << "<text x=\"" << number(y_label_x) << "\" y=\"" << number(y_label_y) << "\" text-anchor=\"middle\" "
      << "font-size=\"14\" transform=\"rotate(-90 " << number(y_label_x) << " " << number(y_label_y) << ")\">"
      << escapeXml(plot.y_label) << "</text>\n";
  svg << "<text x=\"" << number(f.left + f.width / 2) << "\" y=\"" << number(kMarginTop / 2 + 6)
      << "\" text-anchor=\"middle\" font-size=\"16\" font-weight=\"bold\">" << escapeXml(plot.title) << "</text>\n";
  svg << "</g>\n";
}

void drawSeries(std::ostringstream& svg, const Frame& f, const PlotSpec& plot) {
  svg << "<g clip-path=\"url(#plot-area)\">\n";
  for (const PlotSeries& series : plot.series) {
    if (series.style == SeriesStyle::kLine) {
      svg << "<polyline fill=\"none\" stroke=\"" << hex(series.color) << "\" stroke-width=\""
          << number(series.line_width) << "\" points=\"";
      for (std::size_t i = 0; i < series.points.size(); ++i) {
        svg << (i ? " " : "") << number(f.px(series.points[i](0))) << "," << number(f.py(series.points[i](1)));
      }
      svg << "\"/>\n";
      continue;
    }
    for (std::size_t i = 0; i < series.points.size(); ++i) {
      Rgb color = series.color;
      if (!series.values.empty() && plot.color_bar) {
        const ColorBar& bar = *plot.color_bar;
        color = viridis(bar.max > bar.min ? (series.values[i] - bar.min) / (bar.max - bar.min) : 0.0);
      }
      svg << "<circle cx=\"" << number(f.px(series.points[i](0))) << "\" cy=\"" << number(f.py(series.points[i](1)))
          << "\" r=\"" << number(series.marker_radius) << "\" fill=\"" << hex(color) << "\"/>\n";
    }
  }
  svg << "</g>\n";
}

// Legend entries are drawn with <rect>/<line> only, so the <circle> count equals the data points.
void drawLegend(std::ostringstream& svg, const Frame& f, const PlotSpec& plot) {
  const auto entries = std::count_if(plot.series.begin(), plot.series.end(),
                                     [](const PlotSeries& series) { return !series.name.empty(); });
  if (entries == 0) return;
  // A translucent box keeps the entries readable where they overlap the data.
  svg << "<rect x=\"" << number(f.left + f.width - 176) << "\" y=\"" << number(f.top + 4)
      << "\" width=\"170\" height=\"" << number(18.0 * static_cast<double>(entries) + 6)
      << "\" fill=\"white\" fill-opacity=\"0.8\" stroke=\"#ccc\"/>\n";
  double y = f.top + 18;
  for (const PlotSeries& series : plot.series) {
    if (series.name.empty()) continue;
    const double x = f.left + f.width - 170;
    if (series.style == SeriesStyle::kLine) {
      svg << "<line x1=\"" << number(x) << "\" y1=\"" << number(y - 4) << "\" x2=\"" << number(x + 22) << "\" y2=\""
          << number(y - 4) << "\" stroke=\"" << hex(series.color) << "\" stroke-width=\"2\"/>\n";
    } else {
      const Rgb color = series.values.empty() ? series.color : viridis(0.5);
      svg << "<rect x=\"" << number(x + 7) << "\" y=\"" << number(y - 8) << "\" width=\"8\" height=\"8\" fill=\""
          << hex(color) << "\"/>\n";
    }
    svg << "<text x=\"" << number(x + 28) << "\" y=\"" << number(y) << "\" font-family=\"sans-serif\" "
        << "font-size=\"12\">" << escapeXml(series.name) << "</text>\n";
    y += 18;
  }
}

void drawColorBar(std::ostringstream& svg, const Frame& f, const ColorBar& bar) {
  const double x = f.left + f.width + 25, width = 16;
  svg << "<defs><linearGradient id=\"color-bar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">";
  for (int k = 0; k <= 10; ++k) {
    svg << "<stop offset=\"" << number(k / 10.0) << "\" stop-color=\"" << hex(viridis(k / 10.0)) << "\"/>";
  }
  svg << "</linearGradient></defs>\n";
  svg << "<rect x=\"" << number(x) << "\" y=\"" << number(f.top) << "\" width=\"" << number(width) << "\" height=\""
      << number(f.height) << "\" fill=\"url(#color-bar)\" stroke=\"#222\"/>\n";
  const double lo = bar.min, hi = bar.max > bar.min ? bar.max : bar.min + 1.0;
  const std::vector<double> ticks = niceTicks(lo, hi, 5);
  const int decimals = tickDecimals(ticks);
  svg << "<g font-family=\"sans-serif\" font-size=\"11\" fill=\"#222\">\n";
  for (double t : ticks) {
    const double y = f.top + f.height - (t - lo) / (hi - lo) * f.height;
    svg << "<line x1=\"" << number(x + width) << "\" y1=\"" << number(y) << "\" x2=\"" << number(x + width + 4)
        << "\" y2=\"" << number(y) << "\" stroke=\"#222\"/>\n";
    svg << "<text x=\"" << number(x + width + 7) << "\" y=\"" << number(y + 4) << "\">" << number(t, decimals)
        << "</text>\n";
  }
  const double label_x = x + width + 55, label_y = f.top + f.height / 2;
  svg << "<text x=\"" << number(label_x) << "\" y=\"" << number(label_y) << "\" text-anchor=\"middle\" "
      << "transform=\"rotate(-90 " << number(label_x) << " " << number(label_y) << ")\">" << escapeXml(bar.label)
      << "</text>\n</g>\n";
}

}  // namespace

Rgb viridis(double t) {
  static constexpr std::array<Rgb, 9> kAnchors{{{68, 1, 84},
                                                {71, 45, 123},
                                                {59, 82, 139},
                                                {44, 114, 142},
                                                {33, 145, 140},
                                                {40, 174, 128},
                                                {94, 201, 98},
                                                {173, 220, 48},
                                                {253, 231, 37}}};
  const double position = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (kAnchors.size() - 1);
  const auto index = std::min(static_cast<std::size_t>(position), kAnchors.size() - 2);
  const double u = position - static_cast<double>(index);
  auto mix = [u](std::uint8_t a, std::uint8_t b) { return static_cast<std::uint8_t>(std::lround(a + u * (b - a))); };
  const Rgb a = kAnchors[index], b = kAnchors[index + 1];
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

std::vector<double> niceTicks(double min, double max, int target) {
  if (!(max > min) || target < 1) return {min};
  const double span = max - min;
  const int exponent = static_cast<int>(std::floor(std::log10(span / target)));
  // Of 1, 2, 5 and 10 times 10^exponent, the step whose tick count is closest to the target.
  double best_factor = 1.0;
  for (double factor : {2.0, 5.0, 10.0}) {
    const double count = span / (factor * std::pow(10.0, exponent));
    const double best_count = span / (best_factor * std::pow(10.0, exponent));
    if (std::abs(count - target) <= std::abs(best_count - target)) best_factor = factor;
  }
  // Ticks are formed as integer * 10^e or integer / 10^-e so they equal the decimal literal.
  const double scale = std::pow(10.0, std::abs(exponent));
  auto tick = [&](double multiple) { return exponent < 0 ? multiple / scale : multiple * scale; };
  const double step = tick(best_factor);
  std::vector<double> ticks;
  for (double k = std::ceil(min / step - 1e-9); tick(k * best_factor) <= max + 1e-9 * step; k += 1.0) {
    ticks.push_back(k == 0.0 ? 0.0 : tick(k * best_factor));
  }
  return ticks;
}

std::string renderSvg(const PlotSpec& plot) {
  checkSeries(plot);
  const double right = kMarginRight + (plot.color_bar ? kColorBarSpace : 0.0);
  Frame frame{kMarginLeft,
              kMarginTop,
              std::max(50.0, plot.width - kMarginLeft - right),
              std::max(50.0, plot.height - kMarginTop - kMarginBottom),
              plot.x_range.value_or(fittedRange(plot, 0)),
              plot.y_range.value_or(fittedRange(plot, 1))};
  if (plot.equal_aspect) equalizeAspect(frame);

  std::ostringstream svg;
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << plot.width << "\" height=\"" << plot.height
      << "\" viewBox=\"0 0 " << plot.width << " " << plot.height << "\">\n"
      << "<defs><clipPath id=\"plot-area\"><rect x=\"" << number(frame.left) << "\" y=\"" << number(frame.top)
      << "\" width=\"" << number(frame.width) << "\" height=\"" << number(frame.height) << "\"/></clipPath></defs>\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  drawAxes(svg, frame, plot);
  drawSeries(svg, frame, plot);
  drawLegend(svg, frame, plot);
  if (plot.color_bar) drawColorBar(svg, frame, *plot.color_bar);
  svg << "</svg>\n";
  return svg.str();
}

void writeSvg(const std::filesystem::path& path, const PlotSpec& plot) { writeFileAtomically(path, renderSvg(plot)); }

}  // namespace lightloc::localize
