// Per-frame errors and their mean / median / share-within statistics.
#include "lightloc/localize/metrics.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace lightloc::localize {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double mean(const std::vector<double>& values) {
  if (values.empty()) return kNaN;
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

// Shares over `total` frames (posed ones are `values`; the rest count as outside every threshold).
std::vector<ShareWithin> sharesWithin(const std::vector<double>& values, const std::vector<double>& thresholds,
                                      std::size_t total) {
  std::vector<ShareWithin> shares;
  for (double threshold : thresholds) {
    const auto within = std::count_if(values.begin(), values.end(), [&](double v) { return v <= threshold; });
    shares.push_back({threshold, total == 0 ? kNaN : static_cast<double>(within) / static_cast<double>(total)});
  }
  return shares;
}

void checkThresholdList(const std::vector<double>& list, const std::string& field) {
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!(list[i] > 0.0) || !std::isfinite(list[i])) {
      throw InputError("MetricThresholds." + field + "[" + std::to_string(i) + "] must be a finite number > 0");
    }
  }
}

nlohmann::json sharesJson(const std::vector<ShareWithin>& shares) {
  nlohmann::json list = nlohmann::json::array();
  for (const ShareWithin& share : shares)
    list.push_back({{"threshold", share.threshold}, {"fraction", share.fraction}});
  return list;
}

}  // namespace

double orientationErrorDeg(const Eigen::Quaterniond& ground_truth, const Eigen::Quaterniond& predicted) {
  const double dot = std::abs(ground_truth.normalized().dot(predicted.normalized()));
  return 2.0 * std::acos(std::clamp(dot, 0.0, 1.0)) * 180.0 / std::numbers::pi;
}

PoseError poseError(const Eigen::Isometry3d& ground_truth, const Eigen::Isometry3d& predicted) {
  const Eigen::Vector3d difference = ground_truth.translation() - predicted.translation();
  PoseError error;
  error.position_m = difference.norm();
  error.position_xy_m = difference.head<2>().norm();
  error.orientation_deg =
      orientationErrorDeg(Eigen::Quaterniond(ground_truth.linear()), Eigen::Quaterniond(predicted.linear()));
  return error;
}

void validateThresholds(const MetricThresholds& thresholds) {
  checkThresholdList(thresholds.position_m, "position_m");
  checkThresholdList(thresholds.orientation_deg, "orientation_deg");
  checkThresholdList({thresholds.joint_position_m}, "joint_position_m");
  checkThresholdList({thresholds.joint_orientation_deg}, "joint_orientation_deg");
}

double median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const std::size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(middle), values.end());
  const double upper = values[middle];
  if (values.size() % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(middle));
  return 0.5 * (lower + upper);
}

ErrorStatistics summarizeErrors(std::span<const PoseError> errors, const MetricThresholds& thresholds,
                                std::size_t failures) {
  validateThresholds(thresholds);
  std::vector<double> position, position_xy, orientation;
  for (const PoseError& error : errors) {
    position.push_back(error.position_m);
    position_xy.push_back(error.position_xy_m);
    orientation.push_back(error.orientation_deg);
  }
  ErrorStatistics statistics;
  statistics.frames = errors.size();
  statistics.failures = failures;
  statistics.mean_position_m = mean(position);
  statistics.median_position_m = median(position);
  statistics.mean_position_xy_m = mean(position_xy);
  statistics.median_position_xy_m = median(position_xy);
  statistics.mean_orientation_deg = mean(orientation);
  statistics.median_orientation_deg = median(orientation);
  const std::size_t total = statistics.total();
  statistics.position_within = sharesWithin(position, thresholds.position_m, total);
  statistics.orientation_within = sharesWithin(orientation, thresholds.orientation_deg, total);
  const auto joint = std::count_if(errors.begin(), errors.end(), [&](const PoseError& e) {
    return e.position_m <= thresholds.joint_position_m && e.orientation_deg <= thresholds.joint_orientation_deg;
  });
  statistics.joint_within = {thresholds.joint_position_m, thresholds.joint_orientation_deg,
                             total == 0 ? kNaN : static_cast<double>(joint) / static_cast<double>(total)};
  return statistics;
}

nlohmann::json toJson(const ErrorStatistics& statistics) {
  auto pair = [](double mean_value, double median_value) {
    return nlohmann::json{{"mean", mean_value}, {"median", median_value}};
  };
  return {
      {"frames", statistics.total()},
      {"posed", statistics.frames},
      {"failures", statistics.failures},
      {"position_m", pair(statistics.mean_position_m, statistics.median_position_m)},
      {"position_xy_m", pair(statistics.mean_position_xy_m, statistics.median_position_xy_m)},
      {"orientation_deg", pair(statistics.mean_orientation_deg, statistics.median_orientation_deg)},
      {"within_position_m", sharesJson(statistics.position_within)},
      {"within_orientation_deg", sharesJson(statistics.orientation_within)},
      {"within_joint",
       {{"position_m", statistics.joint_within.position_m},
        {"orientation_deg", statistics.joint_within.orientation_deg},
        {"fraction", statistics.joint_within.fraction}}},
  };
}

}  // namespace lightloc::localize
