// What `lightloc eval` reports: errors of every posed frame against the ground truth, per
// sequence and overall, frames without a pose, and runtime per stage; as JSON, a table and plots.
#pragma once

#include "lightloc/localize/metrics_accumulator.h"
#include "lightloc/localize/trajectory_output.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::localize {

// Mean milliseconds per stage over the frames the localizer ran on (failed ones included: they
// cost the same stages), and the median of the total.
struct RuntimeStatistics {
  std::size_t frames = 0;
  StageTimes mean;
  double median_total_ms = 0.0;
  double mean_submits = 0.0;  // Vulkan queue submits per frame
};

// Runtime of the frames that carry a localizer result.
RuntimeStatistics summarizeRuntime(const std::vector<TrajectoryFrame>& frames);

// Frame counts of one sequence: all frames, and those without a pose (failed or missing).
struct FrameCounts {
  std::size_t frames = 0;
  std::size_t unposed = 0;
};

// Collects evaluated sequences; owns their error records (for the plots).
class EvaluationReport {
 public:
  // InputError for a threshold that is not a finite positive number.
  explicit EvaluationReport(MetricThresholds thresholds = {});

  // Scores every posed frame of `frames` against `ground_truth` (one pose per frame, same order)
  // and stores the error in the frame. Mean and median cover posed frames; a frame without a pose
  // is a failure, counted beside them and against every share within a threshold.
  void addSequence(const std::string& name, std::vector<TrajectoryFrame>& frames,
                   const std::vector<Eigen::Isometry3d>& ground_truth);

  // Scores baseline `baseline` (e.g. "class_centre") on the same frames of sequence `name`: one
  // pose per frame, absent = a failure of the baseline.
  void addBaseline(const std::string& baseline, const std::string& name,
                   const std::vector<std::optional<Eigen::Isometry3d>>& poses,
                   const std::vector<Eigen::Isometry3d>& ground_truth);

  const MetricsAccumulator& metrics() const { return metrics_; }
  // The baselines' accumulators by name.
  const std::map<std::string, MetricsAccumulator>& baselines() const { return baselines_; }

  // {"metrics": <toJson(MetricsSummary)>, "baselines": {"<name>": <same layout>}, "frames": {...},
  // "runtime_ms": {...}} (docs/localization.md).
  nlohmann::json toJson() const;

  // A fixed-width table: one row per sequence (each followed by its baselines' rows) and an overall
  // row, then runtime per stage.
  std::string table() const;

  // Writes the trajectory and error-over-frame plots per sequence and the two CDFs into `dir`;
  // returns the files written. Sequences without a posed frame get no plot.
  std::vector<std::filesystem::path> writePlots(const std::filesystem::path& dir) const;

 private:
  MetricThresholds thresholds_;
  MetricsAccumulator metrics_;
  std::map<std::string, MetricsAccumulator> baselines_;
  std::map<std::string, FrameCounts> counts_;
  std::map<std::string, std::vector<TrajectoryFrame>> timed_;  // frames with a localizer result
};

}  // namespace lightloc::localize
