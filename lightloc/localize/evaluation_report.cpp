// Error statistics, runtime and figures of an evaluation run.
#include "lightloc/localize/evaluation_report.h"

#include "base/error.h"
#include "lightloc/localize/eval_plots.h"

#include <cmath>
#include <cstdio>
#include <utility>

namespace lightloc::localize {

namespace {

nlohmann::json runtimeJson(const RuntimeStatistics& r) {
  return {{"frames", r.frames},
          {"voxelize", r.mean.voxelize_ms},
          {"encoder", r.mean.encoder_ms},
          {"heads", r.mean.heads_ms},
          {"solver", r.mean.solver_ms},
          {"total", r.mean.total()},
          {"median_total", r.median_total_ms},
          {"submits", r.mean_submits}};
}

// printf into a std::string; table cells are short.
template <typename... Args>
std::string format(const char* pattern, Args... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, pattern, args...);
  return buffer;
}

// A number, or "-" for the NaN of an empty statistic.
std::string cell(double value, const char* pattern) { return std::isnan(value) ? "-" : format(pattern, value); }

// One table line: frames, failures, mean / median over posed frames (each "-" without one), then
// the shares within thresholds over all frames.
std::string tableRow(const std::string& name, const ErrorStatistics& s) {
  std::string row = format("%-24s %7zu %7zu", name.c_str(), s.total(), s.failures);
  for (auto [value, pattern] : {std::pair{s.mean_position_m, "%9.3f"},
                                {s.median_position_m, "%9.3f"},
                                {s.mean_orientation_deg, "%9.3f"},
                                {s.median_orientation_deg, "%9.3f"}}) {
    row += ' ' + format("%9s", cell(value, pattern).c_str());
  }
  for (const auto* shares : {&s.position_within, &s.orientation_within}) {
    for (const ShareWithin& share : *shares) row += format(" %7s", cell(100.0 * share.fraction, "%6.1f%%").c_str());
  }
  row += format(" %9s", cell(100.0 * s.joint_within.fraction, "%6.1f%%").c_str());
  return row + '\n';
}

}  // namespace

RuntimeStatistics summarizeRuntime(const std::vector<TrajectoryFrame>& frames) {
  RuntimeStatistics r;
  std::vector<double> totals;
  for (const TrajectoryFrame& f : frames) {
    if (!f.localization) continue;
    const StageTimes& t = f.localization->times;
    r.mean.voxelize_ms += t.voxelize_ms;
    r.mean.encoder_ms += t.encoder_ms;
    r.mean.heads_ms += t.heads_ms;
    r.mean.solver_ms += t.solver_ms;
    r.mean_submits += static_cast<double>(f.localization->submits);
    totals.push_back(t.total());
  }
  r.frames = totals.size();
  if (r.frames > 0) {
    const double n = static_cast<double>(r.frames);
    r.mean.voxelize_ms /= n;
    r.mean.encoder_ms /= n;
    r.mean.heads_ms /= n;
    r.mean.solver_ms /= n;
    r.mean_submits /= n;
  }
  r.median_total_ms = median(std::move(totals));
  return r;
}

EvaluationReport::EvaluationReport(MetricThresholds thresholds)
    : thresholds_(thresholds), metrics_(std::move(thresholds)) {}

void EvaluationReport::addSequence(const std::string& name, std::vector<TrajectoryFrame>& frames,
                                   const std::vector<Eigen::Isometry3d>& ground_truth) {
  if (ground_truth.size() != frames.size()) {
    throw Error("EvaluationReport: sequence '" + name + "' has " + std::to_string(frames.size()) + " frames but " +
                std::to_string(ground_truth.size()) + " ground-truth poses");
  }
  if (counts_.count(name)) throw InputError("sequence '" + name + "' is evaluated twice (names must be unique)");
  FrameCounts& counts = counts_[name];
  std::vector<TrajectoryFrame>& timed = timed_[name];
  for (size_t i = 0; i < frames.size(); ++i) {
    TrajectoryFrame& f = frames[i];
    ++counts.frames;
    if (f.sensor_to_world) {
      f.error = metrics_.add(name, f.frame, ground_truth[i], *f.sensor_to_world);
    } else {
      ++counts.unposed;
      metrics_.addFailure(name);
    }
    if (f.localization) timed.push_back(f);
  }
}

void EvaluationReport::addBaseline(const std::string& baseline, const std::string& name,
                                   const std::vector<std::optional<Eigen::Isometry3d>>& poses,
                                   const std::vector<Eigen::Isometry3d>& ground_truth) {
  if (poses.size() != ground_truth.size()) {
    throw Error("EvaluationReport: baseline '" + baseline + "' has " + std::to_string(poses.size()) +
                " poses for the " + std::to_string(ground_truth.size()) + " frames of sequence '" + name + "'");
  }
  MetricsAccumulator& accumulator = baselines_.try_emplace(baseline, thresholds_).first->second;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (poses[i]) {
      accumulator.add(name, i, ground_truth[i], *poses[i]);
    } else {
      accumulator.addFailure(name);
    }
  }
}

nlohmann::json EvaluationReport::toJson() const {
  nlohmann::json frames = nlohmann::json::object(), runtime = nlohmann::json::object();
  FrameCounts all;
  std::vector<TrajectoryFrame> all_timed;
  for (const auto& [name, counts] : counts_) {
    frames[name] = {{"frames", counts.frames}, {"without_pose", counts.unposed}};
    all.frames += counts.frames;
    all.unposed += counts.unposed;
    const std::vector<TrajectoryFrame>& timed = timed_.at(name);
    if (!timed.empty()) runtime[name] = runtimeJson(summarizeRuntime(timed));
    all_timed.insert(all_timed.end(), timed.begin(), timed.end());
  }
  frames["overall"] = {{"frames", all.frames}, {"without_pose", all.unposed}};
  if (!all_timed.empty()) runtime["overall"] = runtimeJson(summarizeRuntime(all_timed));
  nlohmann::json baselines = nlohmann::json::object();
  for (const auto& [baseline, accumulator] : baselines_) baselines[baseline] = localize::toJson(accumulator.summary());
  return {{"metrics", localize::toJson(metrics_.summary())},
          {"baselines", baselines},
          {"frames", frames},
          {"runtime_ms", runtime}};
}

std::string EvaluationReport::table() const {
  const MetricsSummary summary = metrics_.summary();
  std::map<std::string, MetricsSummary> baseline_summaries;
  for (const auto& [baseline, accumulator] : baselines_) baseline_summaries[baseline] = accumulator.summary();
  std::string header = format("%-24s %7s %7s %9s %9s %9s %9s", "sequence", "frames", "no pose", "mean m", "median m",
                              "mean deg", "med deg");
  for (double t : summary.thresholds.position_m) header += format(" %6.2gm", t);
  for (double t : summary.thresholds.orientation_deg) header += format(" %4.2gdeg", t);
  header += format(" %2.2gm&%.2gdeg", summary.thresholds.joint_position_m, summary.thresholds.joint_orientation_deg);
  std::string text = header + '\n' + std::string(header.size(), '-') + '\n';
  // A sequence's row, then one row per baseline on the same frames.
  auto rows = [&](const std::string& label, auto pick) {
    text += tableRow(label, pick(summary));
    for (const auto& [baseline, s] : baseline_summaries) text += tableRow("  baseline " + baseline, pick(s));
  };
  std::vector<TrajectoryFrame> all_timed;
  for (const auto& [sequence_name, counts] : counts_) {
    // A named copy: clang (14) does not let a lambda capture a structured binding.
    const std::string& name = sequence_name;
    rows(name, [&](const MetricsSummary& s) {
      const auto it = s.sequences.find(name);
      return it == s.sequences.end() ? summarizeErrors({}, s.thresholds) : it->second;
    });
    all_timed.insert(all_timed.end(), timed_.at(name).begin(), timed_.at(name).end());
  }
  if (counts_.size() > 1 || counts_.empty()) rows("overall", [](const MetricsSummary& s) { return s.overall; });
  text +=
      "mean and median over the frames with a pose; 'no pose' = failed or missing frames, counted as outside "
      "every share\n";
  if (!all_timed.empty()) {
    const RuntimeStatistics r = summarizeRuntime(all_timed);
    text += format(
        "runtime per frame (mean ms over %zu frames): voxelize %.2f  encoder %.2f  heads %.2f  "
        "solver %.2f  total %.2f (median %.2f); %.1f Vulkan submits per frame\n",
        r.frames, r.mean.voxelize_ms, r.mean.encoder_ms, r.mean.heads_ms, r.mean.solver_ms, r.mean.total(),
        r.median_total_ms, r.mean_submits);
  }
  return text;
}

std::vector<std::filesystem::path> EvaluationReport::writePlots(const std::filesystem::path& dir) const {
  std::vector<std::filesystem::path> written;
  for (const auto& [name, records] : metrics_.sequences()) {
    if (records.empty()) continue;
    const std::filesystem::path trajectory = sequenceOutputPath(dir, name, ".trajectory.svg");
    writeTrajectoryPlot(trajectory, records, name + ": prediction over ground truth");
    const std::filesystem::path position = sequenceOutputPath(dir, name, ".position_error.svg");
    writeErrorOverFramesPlot(position, records, ErrorKind::kPosition, name + ": position error");
    const std::filesystem::path orientation = sequenceOutputPath(dir, name, ".orientation_error.svg");
    writeErrorOverFramesPlot(orientation, records, ErrorKind::kOrientation, name + ": orientation error");
    written.insert(written.end(), {trajectory, position, orientation});
  }
  if (metrics_.frameCount() > 0) {
    written.push_back(dir / "position_error_cdf.svg");
    writeErrorCdfPlot(written.back(), metrics_.sequences(), ErrorKind::kPosition, "position error CDF");
    written.push_back(dir / "orientation_error_cdf.svg");
    writeErrorCdfPlot(written.back(), metrics_.sequences(), ErrorKind::kOrientation, "orientation error CDF");
  }
  return written;
}

}  // namespace lightloc::localize
