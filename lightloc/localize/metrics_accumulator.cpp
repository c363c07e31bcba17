// Per-sequence error records and their JSON summary.
#include "lightloc/localize/metrics_accumulator.h"

#include "base/atomic_file.h"

#include <utility>

namespace lightloc::localize {
namespace {

std::vector<PoseError> errorsOf(const std::vector<FrameRecord>& records) {
  std::vector<PoseError> errors;
  errors.reserve(records.size());
  for (const FrameRecord& record : records) errors.push_back(record.error);
  return errors;
}

}  // namespace

MetricsAccumulator::MetricsAccumulator(MetricThresholds thresholds) : thresholds_(std::move(thresholds)) {
  validateThresholds(thresholds_);
}

PoseError MetricsAccumulator::add(const std::string& sequence, std::size_t frame, const Eigen::Isometry3d& ground_truth,
                                  const Eigen::Isometry3d& predicted) {
  FrameRecord record;
  record.frame = frame;
  record.ground_truth_position = ground_truth.translation();
  record.predicted_position = predicted.translation();
  record.error = poseError(ground_truth, predicted);
  sequences_[sequence].push_back(record);
  return record.error;
}

void MetricsAccumulator::addFailure(const std::string& sequence) {
  sequences_[sequence];  // the sequence is listed even when no frame of it has a pose
  ++failures_[sequence];
}

std::size_t MetricsAccumulator::failureCount() const {
  std::size_t count = 0;
  for (const auto& [name, failures] : failures_) count += failures;
  return count;
}

std::size_t MetricsAccumulator::frameCount() const {
  std::size_t count = 0;
  for (const auto& [name, records] : sequences_) count += records.size();
  return count;
}

MetricsSummary MetricsAccumulator::summary() const {
  MetricsSummary summary;
  summary.thresholds = thresholds_;
  std::vector<PoseError> all;
  for (const auto& [name, records] : sequences_) {
    const std::vector<PoseError> errors = errorsOf(records);
    const auto failed = failures_.find(name);
    summary.sequences[name] = summarizeErrors(errors, thresholds_, failed == failures_.end() ? 0 : failed->second);
    all.insert(all.end(), errors.begin(), errors.end());
  }
  summary.overall = summarizeErrors(all, thresholds_, failureCount());
  return summary;
}

nlohmann::json toJson(const MetricsSummary& summary) {
  nlohmann::json sequences = nlohmann::json::object();
  for (const auto& [name, statistics] : summary.sequences) sequences[name] = toJson(statistics);
  return {
      {"thresholds",
       {{"position_m", summary.thresholds.position_m},
        {"orientation_deg", summary.thresholds.orientation_deg},
        {"joint",
         {{"position_m", summary.thresholds.joint_position_m},
          {"orientation_deg", summary.thresholds.joint_orientation_deg}}}}},
      {"overall", toJson(summary.overall)},
      {"sequences", sequences},
  };
}

void writeSummaryJson(const std::filesystem::path& path, const MetricsSummary& summary) {
  writeFileAtomically(path, toJson(summary).dump(2) + "\n");
}

}  // namespace lightloc::localize
