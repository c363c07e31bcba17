// Frame-by-frame collection of localization errors per sequence, summarised for reports.
#pragma once

#include "lightloc/localize/metrics.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace lightloc::localize {

// One evaluated frame: where it was, where we put it, and the error.
struct FrameRecord {
  std::size_t frame = 0;  // index within its sequence (the caller's numbering)
  Eigen::Vector3d ground_truth_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d predicted_position = Eigen::Vector3d::Zero();
  PoseError error;
};

// Statistics per sequence and over all frames pooled (as the reference reports its means).
struct MetricsSummary {
  MetricThresholds thresholds;
  std::map<std::string, ErrorStatistics> sequences;
  ErrorStatistics overall;
};

// Collects frames as a CLI evaluates them; owns the per-frame records (used by the plots).
class MetricsAccumulator {
 public:
  // Throws InputError when a threshold is not a finite positive number.
  explicit MetricsAccumulator(MetricThresholds thresholds = {});

  // Records frame `frame` of `sequence` and returns its error.
  PoseError add(const std::string& sequence, std::size_t frame, const Eigen::Isometry3d& ground_truth,
                const Eigen::Isometry3d& predicted);
  // Records a frame of `sequence` that has no pose: it counts against every share within a
  // threshold, and beside (not inside) the mean and median.
  void addFailure(const std::string& sequence);

  // The records per sequence, in the order they were added.
  const std::map<std::string, std::vector<FrameRecord>>& sequences() const { return sequences_; }

  // Number of posed frames added over all sequences.
  std::size_t frameCount() const;
  // Number of frames without a pose over all sequences.
  std::size_t failureCount() const;

  // Mean / median / share-within per sequence and overall.
  MetricsSummary summary() const;

 private:
  MetricThresholds thresholds_;
  std::map<std::string, std::vector<FrameRecord>> sequences_;
  std::map<std::string, std::size_t> failures_;
};

// {"thresholds": {...}, "overall": {...}, "sequences": {"<name>": {...}}}; see docs/solvers.md.
nlohmann::json toJson(const MetricsSummary& summary);

// Writes toJson(summary) (indented) to `path` via a temporary file and rename.
void writeSummaryJson(const std::filesystem::path& path, const MetricsSummary& summary);

}  // namespace lightloc::localize
