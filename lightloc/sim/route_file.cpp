// Route parsing. Boreas lidar_poses.csv columns: GPSTime(us), easting, northing, altitude, then
// velocities and angles that the simulator does not need (it derives headings from the path).
#include "lightloc/sim/route_file.h"

#include "base/error.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace lightloc::data::sim {

namespace {

constexpr double kNominalSpeedMps = 10.0;
constexpr double kMinTravelM = 5.0;

std::string lineTag(const std::filesystem::path& file, size_t line) {
  return file.string() + ": line " + std::to_string(line);
}

double parseNumber(const std::string& item, const std::string& tag) {
  char* end = nullptr;
  const double value = std::strtod(item.c_str(), &end);
  if (end == item.c_str() || *end != '\0') throw InputError(tag + ": \"" + item + "\" is not a number");
  if (!std::isfinite(value)) throw InputError(tag + ": non-finite value \"" + item + "\"");
  return value;
}

// Splits a row on `separator` (' ' means any run of blanks) and parses every field.
std::vector<double> parseNumbers(const std::string& text, char separator, const std::string& tag) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  if (separator == ' ') {
    while (stream >> item) values.push_back(parseNumber(item, tag));
  } else {
    while (std::getline(stream, item, separator)) {
      while (!item.empty() && (item.back() == '\r' || item.back() == ' ')) item.pop_back();
      values.push_back(parseNumber(item, tag));
    }
  }
  return values;
}

std::vector<RoutePoint> readBoreasCsv(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot open route file");
  std::vector<RoutePoint> points;
  std::string text;
  size_t line = 0;
  double first_time_us = 0.0;
  while (std::getline(in, text)) {
    ++line;
    if (text.empty() || (line == 1 && text.rfind("GPSTime", 0) == 0)) continue;
    const std::vector<double> v = parseNumbers(text, ',', lineTag(file, line));
    if (v.size() < 4) throw InputError(lineTag(file, line) + ": expected GPSTime, easting, northing, altitude");
    if (points.empty()) first_time_us = v[0];
    points.push_back({Eigen::Vector3d(v[1], v[2], v[3]), (v[0] - first_time_us) * 1e-6});
  }
  return points;
}

std::vector<RoutePoint> readKittiPoses(const RouteSource& source) {
  std::ifstream in(source.file);
  if (!in) throw InputError(source.file.string() + ": cannot open route file");
  std::vector<RoutePoint> points;
  std::string text;
  size_t line = 0;
  while (std::getline(in, text)) {
    ++line;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<double> v = parseNumbers(text, ' ', lineTag(source.file, line));
    if (v.size() != 12) {
      throw InputError(lineTag(source.file, line) + ": expected 12 numbers (3x4 pose), found " +
                       std::to_string(v.size()));
    }
    const Eigen::Vector3d t(v[3], v[7], v[11]);
    // Camera frame (x right, y down, z forward) to x forward, y left, z up.
    const Eigen::Vector3d position = source.up_axis == "-y" ? Eigen::Vector3d(t.z(), -t.x(), -t.y()) : t;
    points.push_back({position, 0.0});
  }
  if (source.times_file) {
    std::ifstream times(*source.times_file);
    if (!times) throw InputError(source.times_file->string() + ": cannot open times file");
    size_t count = 0;
    std::string value;
    while (times >> value) {
      if (count >= points.size()) {
        throw InputError(source.times_file->string() + ": more times than the " + std::to_string(points.size()) +
                         " poses of " + source.file.string());
      }
      points[count].time_s = parseNumber(value, source.times_file->string() + ": entry " + std::to_string(count + 1));
      ++count;
    }
    if (count != points.size()) {
      throw InputError(source.times_file->string() + ": " + std::to_string(count) + " times for " +
                       std::to_string(points.size()) + " poses of " + source.file.string());
    }
    const double t0 = points.empty() ? 0.0 : points.front().time_s;
    for (RoutePoint& p : points) p.time_s -= t0;
  } else {
    double distance = 0.0;
    for (size_t i = 1; i < points.size(); ++i) {
      distance += (points[i].position - points[i - 1].position).norm();
      points[i].time_s = distance / kNominalSpeedMps;
    }
  }
  return points;
}

}  // namespace

std::vector<RoutePoint> readRoute(const RouteSource& source) {
  std::vector<RoutePoint> points = source.format == "boreas_csv" ? readBoreasCsv(source.file) : readKittiPoses(source);
  if (points.size() < 2) throw InputError(source.file.string() + ": a route needs at least 2 poses");
  double travel = 0.0;
  for (size_t i = 1; i < points.size(); ++i) {
    travel += (points[i].position - points[i - 1].position).head<2>().norm();
    if (points[i].time_s < points[i - 1].time_s) {
      throw InputError(source.file.string() + ": pose " + std::to_string(i + 1) + " is earlier than the one before");
    }
  }
  if (travel < kMinTravelM) {
    throw InputError(source.file.string() + ": the route moves only " + std::to_string(travel) + " m (needs " +
                     std::to_string(kMinTravelM) + ")");
  }
  return points;
}

}  // namespace lightloc::data::sim
