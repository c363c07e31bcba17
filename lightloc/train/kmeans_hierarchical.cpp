// Two-level k-means for the hierarchical classifier of the paper's SLAM extension (Sec. 3.2):
// k1 coarse clusters, then k2 fine clusters inside each, as the authors' development build did.
#include "lightloc/train/kmeans.h"

#include "base/error.h"

#include <algorithm>

namespace lightloc::train {
namespace {

// Number of pairwise different points (exact duplicates count once).
int countDistinct(std::vector<Eigen::Vector3d> points) {
  const auto less = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  std::sort(points.begin(), points.end(), less);
  const auto end = std::unique(points.begin(), points.end());
  return static_cast<int>(end - points.begin());
}

}  // namespace

HierarchicalClustering kmeansHierarchical(const std::vector<Eigen::Vector3d>& points, int k1, int k2,
                                          const KMeansOptions& options) {
  if (k2 <= 0) {
    throw InputError("kmeansHierarchical(" + options.what + "): level-2 cluster count k2 = " + std::to_string(k2) +
                     " must be positive");
  }
  const Clustering level1 = kmeans(points, k1, options);

  HierarchicalClustering result;
  result.k1 = k1;
  result.k2 = k2;
  result.level1_centres = level1.centres;
  result.centres.resize(static_cast<Eigen::Index>(k1) * k2, 3);

  std::vector<std::vector<Eigen::Vector3d>> members(k1);
  for (std::size_t i = 0; i < points.size(); ++i) members[level1.labels[i]].push_back(points[i]);

  for (int l1 = 0; l1 < k1; ++l1) {
    const Eigen::Index base = static_cast<Eigen::Index>(l1) * k2;
    const int distinct = members[l1].empty() ? 0 : countDistinct(members[l1]);
    if (distinct == 0) {
      // Only possible with x-y labels: a 3-D centre that is nobody's nearest in x-y. Its slots
      // keep the level-1 centre so that the fine centres still cover the coarse one.
      for (int l2 = 0; l2 < k2; ++l2) result.centres.row(base + l2) = level1.centres.row(l1);
      continue;
    }
    KMeansOptions sub = options;
    sub.seed = options.seed + 1 + static_cast<std::uint64_t>(l1);  // Independent but reproducible draws.
    sub.what = options.what + " level-1 cluster " + std::to_string(l1);
    const int k_eff = std::min(k2, distinct);
    const Clustering level2 = kmeans(members[l1], k_eff, sub);
    // Repeated slots duplicate real centres; ties go to the lowest index, so repeats stay unused.
    for (int l2 = 0; l2 < k2; ++l2) result.centres.row(base + l2) = level2.centres.row(l2 % k_eff);
  }

  // Like the development build: the fine label is the nearest of all k1*k2 centres, and the
  // level-1 label is derived from it (it can differ from level1.labels near cluster borders).
  result.labels = assignLabels(result.centres, points, options.label_metric);
  result.level1_labels.resize(points.size());
  result.level2_labels.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    result.level1_labels[i] = result.labels[i] / k2;
    result.level2_labels[i] = result.labels[i] % k2;
  }
  return result;
}

}  // namespace lightloc::train
