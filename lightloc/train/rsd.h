// Redundant sample downsampling (RSD, LightLoc Algorithm 1): which training frames each epoch of
// regression-head training visits. Two record windows collect each frame's per-epoch median L1
// loss; after each window, every position cluster keeps the frames whose medians varied most
// (still being learned) and drops the steady ones; the last epochs use all frames again.
// See docs/rsd.md for the schedule table and how this differs from the released code.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace lightloc::train {

// How the second selection maps its ranking back to frames.
enum class RsdSecondStage {
  kIntended,  // Keeps the chosen frames of the first kept set (the paper's algorithm).
  kReleased,  // Released bug: positions inside the first kept set are used as frame indices.
};

struct RsdConfig {
  bool enabled = true;        // Off: every epoch visits all frames and nothing is recorded.
  std::uint32_t epochs = 0;   // E, total training epochs.
  double prune_ratio = 0.25;  // r_d: fraction of a cluster dropped at each selection.
  double start_ratio = 0.25;  // r_st: the first record window starts at floor(E * r_st).
  double window_ratio = 0.1;  // Each record window lasts ceil(E * window_ratio) epochs.
  double stop_ratio = 0.85;   // r_sp: all frames again from floor(E * r_sp).
  RsdSecondStage second_stage = RsdSecondStage::kIntended;
  bool reweight = false;  // InfoBatch-style 1/keep_ratio loss weight per selection (release: off).
};

// The epochs at which RSD acts, as the released code derives them from RsdConfig.
struct RsdSchedule {
  double keep_ratio = 1.0;                // clip(1 - prune_ratio, 0.1, 1).
  std::uint32_t first_window_start = 0;   // F: first epoch of the first record window.
  std::uint32_t window_length = 0;        // W: epochs per record window.
  std::uint32_t second_window_start = 0;  // S: first epoch of the second record window.
  std::uint32_t stop_epoch = 0;           // P: first epoch back on all frames.

  // Epoch whose start runs the first selection (F + W).
  std::uint32_t firstSelection() const { return first_window_start + window_length; }
  // Epoch whose start runs the second selection (S + W).
  std::uint32_t secondSelection() const { return second_window_start + window_length; }
};

// Checks every field of `config` and, when enabled, that the windows fit in order before the stop
// epoch; throws InputError naming the field.
void validateRsdConfig(const RsdConfig& config);

// Validates `config` and returns its schedule (all zeros with keep_ratio 1 when disabled).
// Products such as 20 * 0.55 count as the integer they are meant to be (see docs/rsd.md).
RsdSchedule rsdSchedule(const RsdConfig& config);

// Which frame set an epoch visits.
enum class RsdStage {
  kFull = 0,          // All frames: before the first selection, from the stop epoch on, or RSD off.
  kFirstPruned = 1,   // The first kept set.
  kSecondPruned = 2,  // The second kept set.
};

// Per-run RSD state: the trainer begins each epoch here, records every visited frame's median
// L1 loss during record epochs, and checkpoints state(). Epochs must be begun in order.
class RsdSampler {
 public:
  // `frame_clusters[i]` is the (non-negative) position-cluster label of training frame i; `seed`
  // with the epoch number decides every shuffle. Throws InputError for a bad config or labels.
  RsdSampler(const RsdConfig& config, std::vector<int> frame_clusters, std::uint64_t seed);

  // Starts `epoch` (the next one, or the current one again after a restore) and returns its
  // frames shuffled; runs a selection when `epoch` is one of the two selection epochs.
  std::vector<std::uint32_t> beginEpoch(std::uint32_t epoch);

  // True when the frames visited in `epoch` must be record()ed.
  bool recording(std::uint32_t epoch) const;

  // Stores the median L1 loss of `frame`'s sampled voxels in the current record `epoch`; a second
  // call for the same frame and epoch replaces the first. Throws Error on misuse or a non-finite value.
  void record(std::uint32_t epoch, std::uint32_t frame, double median_l1);

  // Loss weight of `frame` in the current epoch: (1/keep_ratio)^stage with reweight, else 1;
  // throws Error for a frame the current epoch does not visit.
  double weight(std::uint32_t frame) const;

  // The frames the current epoch draws from, ascending (all frames in a full stage).
  const std::vector<std::uint32_t>& keptFrames() const { return current_frames_; }
  // Stage of the current epoch (kFull before the first beginEpoch).
  RsdStage stage() const { return stageOf(current_epoch_); }
  // Stage of any epoch under this sampler's schedule.
  RsdStage stageOf(std::int64_t epoch) const;
  // What the last beginEpoch changed ("RSD: epoch 9 keeps 301 of 401 frames (stage 1)"), or "".
  const std::string& lastMessage() const { return last_message_; }

  const RsdConfig& config() const { return config_; }
  const RsdSchedule& schedule() const { return schedule_; }
  std::size_t frameCount() const { return frame_clusters_.size(); }

  // Everything needed to continue after a crash: config, seed, labels, records and kept sets.
  nlohmann::json state() const;
  // Replaces this sampler's progress by a state() saved from the same config, seed and labels;
  // throws InputError naming `source` and the field otherwise (this sampler is then unchanged).
  void restore(const nlohmann::json& state, const std::string& source = "RSD state");

 private:
  // Medians of one record window, frame-major: values[frame * W + (epoch - window start)], NaN = none.
  struct Window {
    std::vector<double> values;
    // Unbiased variance of the frame's W medians, or NaN when one of them is missing.
    double variance(std::uint32_t frame, std::uint32_t length) const;
  };
  // One selection over `candidates` (ascending) ranked by `window`; returns the kept frames, ascending.
  std::vector<std::uint32_t> select(const std::vector<std::uint32_t>& candidates, const Window& window,
                                    bool released_mapping, std::size_t& unranked) const;
  void runSelections(std::uint32_t epoch);
  void setCurrentEpoch(std::int64_t epoch);

  RsdConfig config_;
  RsdSchedule schedule_;
  std::vector<int> frame_clusters_;
  std::uint64_t seed_ = 0;
  std::int64_t current_epoch_ = -1;
  Window windows_[2];
  std::vector<std::uint32_t> first_kept_;   // Empty until the first selection ran.
  std::vector<std::uint32_t> second_kept_;  // Empty until the second selection ran.
  bool first_done_ = false;
  bool second_done_ = false;
  std::vector<std::uint32_t> current_frames_;
  std::vector<std::uint8_t> in_current_;  // Membership of current_frames_, per frame.
  std::string last_message_;
};

}  // namespace lightloc::train
