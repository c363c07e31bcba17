// SC2-PCR (Chen et al., CVPR 2022), the pose solver the LightLoc authors use at test time.
#pragma once

#include "lightloc/localize/pose_estimate.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>

namespace lightloc::localize {

// How SC2-PCR caps the correspondences its N x N graph is built on.
enum class CorrespondenceSubset {
  kFirst,   // the first max_correspondences columns, as the reference does (network output order)
  kRandom,  // a uniformly random subset (kept in input order), drawn with `seed`
};

// Defaults are the reference's: Matcher(inlier_threshold=2) with d_thre=2, num_iterations=10,
// ratio=0.1, nms_radius=0.1, max_points=2000, k1=40, k2=20, no post-refinement. The refinement
// (commented out in the reference, 0.6 m), min_inliers and the random subset are our options.
struct Sc2PcrConfig {
  double inlier_threshold = 2.0;         // metres; scores hypotheses and counts the reported inliers
  double compatibility_threshold = 2.0;  // d_thre: length-consistency scale (hard at d, tight at d/2)
  int power_iterations = 10;             // leading-eigenvector iterations (global and per consensus set)
  double seed_ratio = 0.1;               // hypotheses = max(1, int(N * ratio)) seeds
  double nms_radius = 0.1;               // metres in the source frame for seed non-maximum suppression
  std::size_t max_correspondences = 2000;
  CorrespondenceSubset subset = CorrespondenceSubset::kFirst;
  int k1 = 40;                        // first-stage consensus set size
  int k2 = 20;                        // second-stage consensus set size (weighted SVD)
  int refinement_iterations = 0;      // IRLS rounds on the best pose over all correspondences; 0 = off
  double refinement_threshold = 0.6;  // metres; inlier threshold of that refinement
  std::size_t min_inliers = 10;       // fewer inliers than this -> ok = false
  // Runner-up hypotheses returned in PoseEstimate::alternatives (0 = none, the reference): those
  // with at least min_inliers inliers, most first, each at least alternative_separation_m or
  // alternative_separation_deg away from the best pose and from every one kept before it.
  std::size_t alternatives = 0;
  double alternative_separation_m = 2.0;
  double alternative_separation_deg = 10.0;
  std::uint64_t seed = 0;  // only used by CorrespondenceSubset::kRandom
};

// Robustly fits `target ~ pose * source` (one correspondence per column) with second-order
// spatial compatibility. Deterministic (for kRandom: given the seed). Throws InputError for
// mismatched sizes, non-finite points or an invalid config; returns ok = false with a reason for
// too few correspondences, collinear geometry or no supported hypothesis.
PoseEstimate solveSc2Pcr(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         const Sc2PcrConfig& config = {});

// Throws InputError naming the first Sc2PcrConfig field that is out of range.
void validateConfig(const Sc2PcrConfig& config);

}  // namespace lightloc::localize
