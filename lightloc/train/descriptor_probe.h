// The information probe (docs/training.md, "Is the information there?"): closed-form ridge
// regressions from what the regressor sees (class, descriptor, the voxel's LiDAR point) to its
// target world coordinate, fitted on the training frames and scored on training and test frames
// beside the trained regressor on the same voxels. If a linear probe beats the per-frame-constant
// predictor clearly and the trained MLP does not, the SCR recipe is at fault; if no probe does,
// the descriptors do not carry the information.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace lightloc::rt {
class Context;
}
namespace lightloc::model {
class LightLocModel;
}

namespace lightloc::train {

// Sampled stride-8 voxels of a set of frames: what the regressor sees and what it should predict.
struct ProbeRows {
  uint64_t channels = 0;
  std::vector<uint32_t> frame;            // per row: index of its frame in the collected set
  std::vector<uint32_t> true_class;       // per row: nearest centre (x-y) of the frame's true position
  std::vector<uint32_t> predicted_class;  // per row: the model's classifier's decision for the frame
  std::vector<float> descriptor;          // rows x channels, the frozen encoder's output
  std::vector<Eigen::Vector3d> lidar;     // the voxel's pooled LiDAR point (the solver's source)
  std::vector<Eigen::Vector3d> target;    // its pooled world point, mean-centred metres
  std::vector<Eigen::Vector3d> model;     // the trained regressor's prediction (inference path)
  // A hand-made reference descriptor of the same voxel, no network involved: the share of occupied
  // stride-1 voxels in each of the 5 x 5 x 3 stride-8 cells around it (sensor frame). It tells
  // whether the local geometry itself identifies places (the upper bound an encoder could reach
  // at this scale) apart from what the frozen encoder makes of it.
  std::vector<float> context;  // rows x kContextChannels
  static constexpr uint64_t kContextChannels = 75;
  std::size_t rows() const { return frame.size(); }
};

// Loads frame i's points (x, y, z, intensity in the sensor frame).
using ProbeFrameLoader = std::function<std::vector<Eigen::Vector4f>(std::size_t)>;

// Encodes each frame with `model` (no augmentation, as at test time), runs its heads, and keeps up
// to `voxels_per_frame` random voxels per frame (seeded). `poses` are the frames' true poses.
ProbeRows collectProbeRows(rt::Context& context, model::LightLocModel& model, const ProbeFrameLoader& load,
                           const std::vector<Eigen::Isometry3d>& poses, uint32_t voxels_per_frame, uint64_t seed,
                           const std::function<void(std::size_t, std::size_t)>& progress = {});

// How well one predictor does on a set of rows.
struct ProbeScore {
  double l1 = 0.0;            // mean |dx| + |dy| + |dz|, metres (the SCR loss)
  double median_error = 0.0;  // median Euclidean error, metres
  double within_2m = 0.0;     // share of rows within 2 m (the solver's inlier threshold)
};

struct ProbeResult {
  std::string name;  // e.g. "class x (1, descriptor)"
  std::string fit;   // what it is fitted on
  ProbeScore train;  // on the training rows it was fitted on
  ProbeScore test;   // on the test rows
};

// Runs every probe: per-frame constant (an oracle: each frame's own mean target), per-class
// constant, and ridge regressions (penalty `ridge` relative to the mean feature variance, intercepts
// free) from [class one-hot, descriptor], class x (1, LiDAR point), class x (1, descriptor) and
// class x (1, LiDAR point, descriptor); the nearest training descriptor of the same class (a
// memorisation probe; on the training set it skips the row's own frame); then the trained
// regressor. Classes are the true ones.
std::vector<ProbeResult> runProbes(const ProbeRows& train, const ProbeRows& test, uint32_t classes, double ridge);

// Which classes the nearest-neighbour search may look in for a query row.
enum class SearchClasses {
  kTrue,       // the frame's true cluster (the information probe)
  kPredicted,  // the classifier's decision (what a deployed memory would do)
  kAll,        // every training row (no classification guidance)
};

// Each query row's prediction by the nearest training row of the same class: by descriptor, or by
// the occupancy context when `use_context` (the memorisation probes of runProbes; a query row of
// the training set itself skips its own frame when `exclude_same_frame`).
std::vector<Eigen::Vector3d> nearestNeighbourTargets(const ProbeRows& train, const ProbeRows& query, uint32_t classes,
                                                     bool use_context, bool exclude_same_frame,
                                                     SearchClasses search = SearchClasses::kTrue);

// Scores predictions against targets.
ProbeScore scorePredictions(const std::vector<Eigen::Vector3d>& predicted, const std::vector<Eigen::Vector3d>& target);

}  // namespace lightloc::train
