// K-means clustering of training positions: the classification labels of LightLoc's sample
// classification guidance (SCG). Mirrors what the released code gets from
// sklearn.cluster.KMeans (greedy k-means++, Lloyd, n_init restarts, relative tolerance) and its
// x-y nearest-centre labelling; see docs/slam.md for the differences.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::train {

// Which coordinates decide a point's label once the centres are fixed. The released code fits
// the centres in 3-D but labels every frame by the nearest centre in x-y.
enum class LabelMetric { kXY, kXYZ };

struct KMeansOptions {
  int max_iter = 300;      // Lloyd iterations per restart.
  double tol = 1e-4;       // Relative: stop when the total squared centre shift <= tol * mean per-axis variance.
  int n_init = 10;         // k-means++ restarts; the one with the lowest inertia is kept.
  std::uint64_t seed = 0;  // Seeds the std::mt19937_64 that draws every restart.
  LabelMetric label_metric = LabelMetric::kXY;
  std::string what = "positions";  // Names the input in error messages (e.g. the pose file).
};

// A flat clustering: centres (k x 3), one label per input point and the 3-D inertia of the fit.
struct Clustering {
  Eigen::MatrixX3d centres;
  std::vector<int> labels;  // Nearest centre under KMeansOptions::label_metric.
  double inertia = 0.0;     // Sum of squared 3-D distances to the fitted (Lloyd) assignment.
};

// Two-level clustering: k1 level-1 centres, then k2 centres inside each level-1 cluster.
// Flat centre l1 * k2 + l2 is centre l2 of level-1 cluster l1.
struct HierarchicalClustering {
  int k1 = 0;
  int k2 = 0;
  Eigen::MatrixX3d level1_centres;  // k1 x 3.
  Eigen::MatrixX3d centres;         // (k1 * k2) x 3, the fine centres.
  std::vector<int> labels;          // Flat fine label per point, nearest of all fine centres.
  std::vector<int> level1_labels;   // labels[i] / k2.
  std::vector<int> level2_labels;   // labels[i] % k2.
};

// Clusters `points` into k groups; throws InputError for k <= 0, k > points.size(), bad options
// or non-finite points. Deterministic for a given options.seed.
Clustering kmeans(const std::vector<Eigen::Vector3d>& points, int k, const KMeansOptions& options = {});

// Runs kmeans with k1 on all points, then kmeans with k2 on each level-1 cluster's members.
// A level-1 cluster with fewer than k2 distinct members gets one centre per distinct member and
// the rest of its k2 slots repeat those centres; nearestCentre breaks ties towards the lowest
// index, so the repeats never receive labels.
HierarchicalClustering kmeansHierarchical(const std::vector<Eigen::Vector3d>& points, int k1, int k2,
                                          const KMeansOptions& options = {});

// Index of the centre (row of `centres`) nearest to `point` under `metric`; the lowest index wins ties.
int nearestCentre(const Eigen::MatrixX3d& centres, const Eigen::Vector3d& point, LabelMetric metric = LabelMetric::kXY);

// Labels every point by its nearest centre (as nearestCentre), e.g. to label the frames of a
// regression run from centres loaded from disk.
std::vector<int> assignLabels(const Eigen::MatrixX3d& centres, const std::vector<Eigen::Vector3d>& points,
                              LabelMetric metric = LabelMetric::kXY);

}  // namespace lightloc::train
