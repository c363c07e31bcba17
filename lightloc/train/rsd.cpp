// Redundant sample downsampling: schedule, per-cluster selections, epoch frame lists and the
// checkpoint state.
#include "lightloc/train/rsd.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "base/error.h"

namespace lightloc::train {
namespace {

// Ratios such as 0.1 or 0.55 have no exact binary value, so E * ratio can land a hair below the
// integer it stands for (20 * (0.25 + 0.1 + 0.2) = 10.999999999999998). Within this tolerance a
// product counts as that integer; no meaningful schedule is this close to a rounding boundary.
constexpr double kIntegerTolerance = 1e-9;

std::uint32_t floorTolerant(double x) { return static_cast<std::uint32_t>(std::floor(x + kIntegerTolerance)); }
std::uint32_t ceilTolerant(double x) { return static_cast<std::uint32_t>(std::ceil(x - kIntegerTolerance)); }

std::string formatNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Throws unless `value` lies in the range; `lo_open` / `hi_open` exclude the bound.
void checkRatio(const char* field, double value, double lo, bool lo_open, double hi, bool hi_open) {
  const bool below = lo_open ? !(value > lo) : !(value >= lo);
  const bool above = hi_open ? !(value < hi) : !(value <= hi);
  if (!std::isfinite(value) || below || above) {
    throw InputError("RSD config: " + std::string(field) + " is " + formatNumber(value) + ", expected a value in " +
                     (lo_open ? "(" : "[") + formatNumber(lo) + ", " + formatNumber(hi) + (hi_open ? ")" : "]"));
  }
}

std::string range(std::uint32_t begin, std::uint32_t end) {
  return "[" + std::to_string(begin) + ", " + std::to_string(end) + ")";
}

constexpr const char* kStateFormat = "lightloc-rsd-state";
constexpr int kStateVersion = 1;

nlohmann::json configToJson(const RsdConfig& config) {
  return {{"enabled", config.enabled},
          {"epochs", config.epochs},
          {"prune_ratio", config.prune_ratio},
          {"start_ratio", config.start_ratio},
          {"window_ratio", config.window_ratio},
          {"stop_ratio", config.stop_ratio},
          {"second_stage", config.second_stage == RsdSecondStage::kReleased ? "released" : "intended"},
          {"reweight", config.reweight}};
}

// True for an integer >= 0, whether nlohmann holds it as signed (built in memory) or unsigned (parsed).
bool isNonNegativeInteger(const nlohmann::json& j) {
  return j.is_number_unsigned() || (j.is_number_integer() && j.get<std::int64_t>() >= 0);
}

[[noreturn]] void stateError(const std::string& source, const std::string& field, const std::string& problem) {
  throw InputError(source + ": field '" + field + "' " + problem);
}

const nlohmann::json& member(const nlohmann::json& object, const std::string& key, const std::string& source) {
  if (!object.is_object() || !object.contains(key)) stateError(source, key, "is missing");
  return object.at(key);
}

const nlohmann::json& arrayOf(const nlohmann::json& j, std::size_t size, const std::string& field,
                              const std::string& source) {
  if (!j.is_array() || j.size() != size) {
    stateError(source, field,
               "must be an array of " + std::to_string(size) + " entries, found " +
                   (j.is_array() ? std::to_string(j.size()) + " entries" : j.type_name()));
  }
  return j;
}

// Frame lists as state() writes them: null before the selection ran, else an array of frame indices.
bool readFrames(const nlohmann::json& j, const std::string& field, const std::string& source,
                std::vector<std::uint32_t>& frames) {
  frames.clear();
  if (j.is_null()) return false;
  if (!j.is_array()) stateError(source, field, "must be null or an array of frame indices");
  for (const nlohmann::json& frame : j) {
    if (!isNonNegativeInteger(frame) || frame.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
      stateError(source, field, "holds " + frame.dump() + ", not a frame index");
    }
    frames.push_back(frame.get<std::uint32_t>());
  }
  return true;
}

}  // namespace

void validateRsdConfig(const RsdConfig& config) { (void)rsdSchedule(config); }

RsdSchedule rsdSchedule(const RsdConfig& config) {
  if (config.epochs == 0) throw InputError("RSD config: epochs is 0, training needs at least one epoch");
  checkRatio("prune_ratio", config.prune_ratio, 0.0, false, 1.0, false);
  checkRatio("start_ratio", config.start_ratio, 0.0, false, 1.0, true);
  checkRatio("window_ratio", config.window_ratio, 0.0, true, 1.0, true);
  checkRatio("stop_ratio", config.stop_ratio, 0.0, true, 1.0, false);
  RsdSchedule schedule;
  if (!config.enabled) return schedule;
  if (!(config.start_ratio < config.stop_ratio)) {
    throw InputError("RSD config: start_ratio " + formatNumber(config.start_ratio) + " must be below stop_ratio " +
                     formatNumber(config.stop_ratio));
  }
  const double epochs = config.epochs;
  // The released code's formulas, term for term (datasets/rsd.py), so the table in docs/rsd.md holds.
  const double keep_windows_ratio = ((config.stop_ratio - config.start_ratio) - 2.0 * config.window_ratio) / 2.0;
  schedule.keep_ratio = std::clamp(1.0 - config.prune_ratio, 0.1, 1.0);
  schedule.first_window_start = floorTolerant(epochs * config.start_ratio);
  schedule.window_length = ceilTolerant(epochs * config.window_ratio);
  schedule.second_window_start =
      floorTolerant(epochs * (config.start_ratio + config.window_ratio + keep_windows_ratio));
  schedule.stop_epoch = floorTolerant(epochs * config.stop_ratio);
  const std::uint32_t w = schedule.window_length;
  const std::string at = " with epochs " + std::to_string(config.epochs);
  if (w < 2) {
    throw InputError("RSD config: window_ratio " + formatNumber(config.window_ratio) + at +
                     " gives a record window of " + std::to_string(w) +
                     " epoch; the loss variance needs at least 2 (raise window_ratio or epochs, or disable RSD)");
  }
  if (schedule.firstSelection() > schedule.second_window_start) {
    throw InputError("RSD config: the record windows overlap" + at + ": the first covers epochs " +
                     range(schedule.first_window_start, schedule.firstSelection()) + ", the second starts at " +
                     std::to_string(schedule.second_window_start) +
                     " (stop_ratio - start_ratio must be at least 2 x window_ratio)");
  }
  if (schedule.secondSelection() >= schedule.stop_epoch) {
    throw InputError("RSD config: the second record window " +
                     range(schedule.second_window_start, schedule.secondSelection()) + at +
                     " does not end before the stop epoch " + std::to_string(schedule.stop_epoch) +
                     " = floor(epochs x stop_ratio), so no epoch would train on the second kept set");
  }
  return schedule;
}

double RsdSampler::Window::variance(std::uint32_t frame, std::uint32_t length) const {
  const double* v = values.data() + static_cast<std::size_t>(frame) * length;
  double mean = 0.0;
  for (std::uint32_t i = 0; i < length; ++i) {
    if (std::isnan(v[i])) return std::numeric_limits<double>::quiet_NaN();
    mean += v[i];
  }
  mean /= length;
  double squares = 0.0;
  for (std::uint32_t i = 0; i < length; ++i) squares += (v[i] - mean) * (v[i] - mean);
  return squares / (length - 1);
}

RsdSampler::RsdSampler(const RsdConfig& config, std::vector<int> frame_clusters, std::uint64_t seed)
    : config_(config), schedule_(rsdSchedule(config)), frame_clusters_(std::move(frame_clusters)), seed_(seed) {
  if (frame_clusters_.empty()) throw InputError("RSD: frame_clusters is empty, there are no training frames");
  if (frame_clusters_.size() > std::numeric_limits<std::uint32_t>::max()) {
    throw InputError("RSD: " + std::to_string(frame_clusters_.size()) +
                     " training frames exceed the 32-bit frame index");
  }
  for (std::size_t i = 0; i < frame_clusters_.size(); ++i) {
    if (frame_clusters_[i] < 0) {
      throw InputError("RSD: frame_clusters[" + std::to_string(i) + "] is " + std::to_string(frame_clusters_[i]) +
                       ", cluster labels must be non-negative");
    }
  }
  for (Window& window : windows_) {
    window.values.assign(frame_clusters_.size() * schedule_.window_length, std::numeric_limits<double>::quiet_NaN());
  }
  setCurrentEpoch(-1);
}

RsdStage RsdSampler::stageOf(std::int64_t epoch) const {
  if (!config_.enabled || epoch < schedule_.firstSelection() || epoch >= schedule_.stop_epoch) return RsdStage::kFull;
  return epoch < schedule_.secondSelection() ? RsdStage::kFirstPruned : RsdStage::kSecondPruned;
}

bool RsdSampler::recording(std::uint32_t epoch) const {
  if (!config_.enabled) return false;
  const auto in = [&](std::uint32_t start) { return epoch >= start && epoch < start + schedule_.window_length; };
  return in(schedule_.first_window_start) || in(schedule_.second_window_start);
}

std::vector<std::uint32_t> RsdSampler::beginEpoch(std::uint32_t epoch) {
  if (epoch >= config_.epochs) {
    throw Error("RSD: epoch " + std::to_string(epoch) + " begun, but training has " + std::to_string(config_.epochs) +
                " epochs");
  }
  // Re-beginning the current epoch is how a run resumes from a state saved mid-epoch; its
  // records so far stay valid because the shuffle, and so the epoch's steps, repeat exactly.
  if (epoch != current_epoch_ && epoch != current_epoch_ + 1) {
    throw Error("RSD: epoch " + std::to_string(epoch) + " begun after epoch " + std::to_string(current_epoch_) +
                "; epochs run in order (restore() the saved state to resume a run)");
  }
  last_message_.clear();
  runSelections(epoch);
  setCurrentEpoch(epoch);
  if (config_.enabled && epoch == schedule_.stop_epoch) {
    last_message_ =
        "RSD: epoch " + std::to_string(epoch) + " returns to all " + std::to_string(frameCount()) + " frames";
  }
  std::vector<std::uint32_t> frames = current_frames_;
  std::seed_seq seeds{static_cast<std::uint32_t>(seed_), static_cast<std::uint32_t>(seed_ >> 32), epoch};
  std::mt19937_64 rng(seeds);
  std::shuffle(frames.begin(), frames.end(), rng);
  return frames;
}

void RsdSampler::record(std::uint32_t epoch, std::uint32_t frame, double median_l1) {
  const std::string what = "RSD: record(epoch " + std::to_string(epoch) + ", frame " + std::to_string(frame) + ")";
  if (!recording(epoch)) throw Error(what + ": epoch " + std::to_string(epoch) + " is not a record epoch");
  if (epoch != current_epoch_) throw Error(what + ": the current epoch is " + std::to_string(current_epoch_));
  if (frame >= frameCount()) throw Error(what + ": there are " + std::to_string(frameCount()) + " frames");
  if (!in_current_[frame]) throw Error(what + ": the frame is not in this epoch's set");
  if (!std::isfinite(median_l1)) throw Error(what + ": the median loss is " + formatNumber(median_l1));
  const bool first = epoch < schedule_.firstSelection();
  const std::uint32_t start = first ? schedule_.first_window_start : schedule_.second_window_start;
  windows_[first ? 0 : 1].values[static_cast<std::size_t>(frame) * schedule_.window_length + (epoch - start)] =
      median_l1;
}

double RsdSampler::weight(std::uint32_t frame) const {
  if (frame >= frameCount() || !in_current_[frame]) {
    throw Error("RSD: weight(frame " + std::to_string(frame) + ") for a frame outside the current epoch's set");
  }
  if (!config_.reweight) return 1.0;
  // Each selection leaves keep_ratio of the frames standing for all of them, so the weight
  // compounds as in the release, which multiplies the kept frames' weights at both selections.
  return std::pow(1.0 / schedule_.keep_ratio, static_cast<int>(stage()));
}

std::vector<std::uint32_t> RsdSampler::select(const std::vector<std::uint32_t>& candidates, const Window& window,
                                              bool released_mapping, std::size_t& unranked) const {
  std::map<int, std::vector<std::uint32_t>> positions_by_cluster;  // Positions into `candidates`, ascending.
  for (std::uint32_t pos = 0; pos < candidates.size(); ++pos) {
    positions_by_cluster[frame_clusters_[candidates[pos]]].push_back(pos);
  }
  std::vector<std::uint32_t> kept_positions;
  unranked = 0;
  for (const auto& [cluster, positions] : positions_by_cluster) {
    // At least one frame per cluster: int(keep_ratio * n) alone would empty clusters of one frame
    // (the release does), leaving their area untrained for the rest of the pruned epochs.
    const std::size_t quota =
        std::max<std::size_t>(1, floorTolerant(schedule_.keep_ratio * static_cast<double>(positions.size())));
    std::vector<std::pair<double, std::uint32_t>> ranked;  // (variance, position)
    for (std::uint32_t pos : positions) {
      const double variance = window.variance(candidates[pos], schedule_.window_length);
      if (std::isnan(variance)) {
        // Missing a record (e.g. a dropped last batch): without a ranking it is kept, never pruned blindly.
        kept_positions.push_back(pos);
        ++unranked;
      } else {
        ranked.emplace_back(variance, pos);
      }
    }
    const std::size_t keep = std::min(quota, ranked.size());
    // Largest variance first; equal variances keep the lower frame index, so runs are reproducible.
    std::partial_sort(
        ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(keep), ranked.end(),
        [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
    for (std::size_t i = 0; i < keep; ++i) kept_positions.push_back(ranked[i].second);
  }
  std::vector<std::uint32_t> kept;
  kept.reserve(kept_positions.size());
  // The released bug: the position inside `candidates` is taken for the frame index itself.
  for (std::uint32_t pos : kept_positions) kept.push_back(released_mapping ? pos : candidates[pos]);
  std::sort(kept.begin(), kept.end());
  return kept;
}

void RsdSampler::runSelections(std::uint32_t epoch) {
  if (!config_.enabled) return;
  const auto report = [&](int stage, std::size_t from, std::size_t kept, std::size_t unranked) {
    last_message_ = "RSD: epoch " + std::to_string(epoch) + " keeps " + std::to_string(kept) + " of " +
                    std::to_string(frameCount()) + " frames (stage " + std::to_string(stage);
    if (stage == 2) last_message_ += ", from " + std::to_string(from);
    if (unranked > 0) last_message_ += "; " + std::to_string(unranked) + " without a full loss window kept unranked";
    last_message_ += ")";
  };
  if (!first_done_ && epoch >= schedule_.firstSelection()) {
    std::vector<std::uint32_t> all(frameCount());
    for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
    std::size_t unranked = 0;
    first_kept_ = select(all, windows_[0], false, unranked);
    first_done_ = true;
    report(1, all.size(), first_kept_.size(), unranked);
  }
  if (!second_done_ && epoch >= schedule_.secondSelection()) {
    std::size_t unranked = 0;
    second_kept_ = select(first_kept_, windows_[1], config_.second_stage == RsdSecondStage::kReleased, unranked);
    second_done_ = true;
    report(2, first_kept_.size(), second_kept_.size(), unranked);
  }
}

void RsdSampler::setCurrentEpoch(std::int64_t epoch) {
  current_epoch_ = epoch;
  const RsdStage stage = stageOf(epoch);
  if (stage == RsdStage::kFull) {
    current_frames_.resize(frameCount());
    for (std::uint32_t i = 0; i < current_frames_.size(); ++i) current_frames_[i] = i;
  } else {
    current_frames_ = stage == RsdStage::kFirstPruned ? first_kept_ : second_kept_;
  }
  in_current_.assign(frameCount(), 0);
  for (std::uint32_t frame : current_frames_) in_current_[frame] = 1;
}

nlohmann::json RsdSampler::state() const {
  nlohmann::json windows = nlohmann::json::array();
  for (const Window& window : windows_) {
    nlohmann::json columns = nlohmann::json::array();  // One array of per-frame medians per record epoch.
    for (std::uint32_t column = 0; column < schedule_.window_length; ++column) {
      nlohmann::json medians = nlohmann::json::array();
      for (std::size_t frame = 0; frame < frameCount(); ++frame) {
        const double value = window.values[frame * schedule_.window_length + column];
        medians.push_back(std::isnan(value) ? nlohmann::json(nullptr) : nlohmann::json(value));
      }
      columns.push_back(std::move(medians));
    }
    windows.push_back(std::move(columns));
  }
  return {{"format", kStateFormat},
          {"version", kStateVersion},
          {"config", configToJson(config_)},
          {"seed", seed_},
          {"frame_clusters", frame_clusters_},
          {"current_epoch", current_epoch_},
          {"windows", std::move(windows)},
          {"first_kept", first_done_ ? nlohmann::json(first_kept_) : nlohmann::json(nullptr)},
          {"second_kept", second_done_ ? nlohmann::json(second_kept_) : nlohmann::json(nullptr)}};
}

void RsdSampler::restore(const nlohmann::json& state, const std::string& source) {
  if (member(state, "format", source) != kStateFormat)
    stateError(source, "format", "is not \"" + std::string(kStateFormat) + "\"");
  if (member(state, "version", source) != kStateVersion) {
    stateError(source, "version",
               "is " + state.at("version").dump() + ", this build reads " + std::to_string(kStateVersion));
  }
  const nlohmann::json expected_config = configToJson(config_);
  const nlohmann::json& saved_config = member(state, "config", source);
  for (const auto& [key, value] : expected_config.items()) {
    const nlohmann::json& saved = member(saved_config, key, source);
    if (saved != value) {
      stateError(source, "config." + key, "is " + saved.dump() + " in the state but " + value.dump() + " in this run");
    }
  }
  const nlohmann::json& seed = member(state, "seed", source);
  if (!isNonNegativeInteger(seed) || seed.get<std::uint64_t>() != seed_) {
    stateError(source, "seed", "is " + seed.dump() + " in the state but " + std::to_string(seed_) + " in this run");
  }
  const nlohmann::json& clusters =
      arrayOf(member(state, "frame_clusters", source), frameCount(), "frame_clusters", source);
  for (std::size_t i = 0; i < frameCount(); ++i) {
    if (clusters[i] != frame_clusters_[i]) {
      stateError(
          source, "frame_clusters[" + std::to_string(i) + "]",
          "is " + clusters[i].dump() + " in the state but " + std::to_string(frame_clusters_[i]) + " in this run");
    }
  }
  const nlohmann::json& epoch_json = member(state, "current_epoch", source);
  if (!epoch_json.is_number_integer() || epoch_json.get<std::int64_t>() < -1 ||
      epoch_json.get<std::int64_t>() >= static_cast<std::int64_t>(config_.epochs)) {
    stateError(source, "current_epoch",
               "is " + epoch_json.dump() + ", expected -1 .. " + std::to_string(config_.epochs - 1));
  }
  const std::int64_t epoch = epoch_json.get<std::int64_t>();

  Window windows[2];
  const nlohmann::json& windows_json = arrayOf(member(state, "windows", source), 2, "windows", source);
  for (std::size_t w = 0; w < 2; ++w) {
    const std::string field = "windows[" + std::to_string(w) + "]";
    const nlohmann::json& columns = arrayOf(windows_json[w], schedule_.window_length, field, source);
    windows[w].values.assign(frameCount() * schedule_.window_length, std::numeric_limits<double>::quiet_NaN());
    for (std::uint32_t column = 0; column < schedule_.window_length; ++column) {
      const std::string column_field = field + "[" + std::to_string(column) + "]";
      const nlohmann::json& medians = arrayOf(columns[column], frameCount(), column_field, source);
      for (std::size_t frame = 0; frame < frameCount(); ++frame) {
        const nlohmann::json& value = medians[frame];
        if (value.is_null()) continue;
        if (!value.is_number() || !std::isfinite(value.get<double>())) {
          stateError(source, column_field + "[" + std::to_string(frame) + "]",
                     "is " + value.dump() + ", not a median loss");
        }
        windows[w].values[frame * schedule_.window_length + column] = value.get<double>();
      }
    }
  }

  // The kept sets must be exactly what the selections give on the saved records, which catches a
  // state edited by hand or saved by a build that selects differently.
  std::vector<std::uint32_t> kept[2];
  const bool done[2] = {readFrames(member(state, "first_kept", source), "first_kept", source, kept[0]),
                        readFrames(member(state, "second_kept", source), "second_kept", source, kept[1])};
  const std::int64_t selection_epoch[2] = {schedule_.firstSelection(), schedule_.secondSelection()};
  for (int s = 0; s < 2; ++s) {
    const std::string field = s == 0 ? "first_kept" : "second_kept";
    const bool should_be_done = config_.enabled && epoch >= selection_epoch[s];
    if (done[s] != should_be_done) {
      stateError(source, field,
                 std::string(done[s] ? "is set" : "is null") + " but current_epoch is " + std::to_string(epoch));
    }
    if (!done[s]) continue;
    std::vector<std::uint32_t> candidates;
    if (s == 0) {
      candidates.resize(frameCount());
      for (std::uint32_t i = 0; i < candidates.size(); ++i) candidates[i] = i;
    }
    std::size_t unranked = 0;
    const bool released = s == 1 && config_.second_stage == RsdSecondStage::kReleased;
    if (select(s == 0 ? candidates : kept[0], windows[s], released, unranked) != kept[s]) {
      stateError(source, field, "does not match the selection from the saved loss records");
    }
  }

  for (int w = 0; w < 2; ++w) windows_[w] = std::move(windows[w]);
  first_kept_ = std::move(kept[0]);
  second_kept_ = std::move(kept[1]);
  first_done_ = done[0];
  second_done_ = done[1];
  last_message_.clear();
  setCurrentEpoch(epoch);
}

}  // namespace lightloc::train
