// RANSAC with an edge-length prefilter, local optimisation on new best hypotheses and the
// standard adaptive stopping rule.
#include "lightloc/localize/ransac.h"

#include "base/error.h"
#include "lightloc/localize/rigid_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>

namespace lightloc::localize {
namespace {

// Iterations needed so that, with probability `confidence`, at least one sample of 3 drawn from
// a set with this inlier ratio was all inliers.
long long requiredIterations(double inlier_ratio, double confidence, int max_iterations) {
  const double all_inlier_probability = inlier_ratio * inlier_ratio * inlier_ratio;
  if (all_inlier_probability >= 1.0) return 1;
  if (all_inlier_probability <= 0.0) return max_iterations;
  const double needed = std::ceil(std::log(1.0 - confidence) / std::log(1.0 - all_inlier_probability));
  return static_cast<long long>(std::min(needed, static_cast<double>(max_iterations)));
}

// Rejects samples whose pairwise distances disagree: a rigid motion preserves them, so such a
// triple contains an outlier and is not worth an SVD and a scoring pass.
bool edgeLengthsAgree(const Eigen::Matrix3d& source, const Eigen::Matrix3d& target, double similarity) {
  if (similarity <= 0.0) return true;
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      const double source_length = (source.col(a) - source.col(b)).norm();
      const double target_length = (target.col(a) - target.col(b)).norm();
      if (source_length < target_length * similarity || target_length < source_length * similarity) return false;
    }
  }
  return true;
}

std::array<Eigen::Index, 3> drawSample(std::mt19937_64& rng, Eigen::Index count) {
  std::uniform_int_distribution<Eigen::Index> pick(0, count - 1);
  std::array<Eigen::Index, 3> sample{pick(rng), 0, 0};
  do sample[1] = pick(rng);
  while (sample[1] == sample[0]);
  do sample[2] = pick(rng);
  while (sample[2] == sample[0] || sample[2] == sample[1]);
  return sample;
}

}  // namespace

void validateConfig(const RansacConfig& config) {
  auto fail = [](const std::string& field, const std::string& rule) {
    throw InputError("RansacConfig." + field + " must be " + rule);
  };
  if (!(config.inlier_threshold > 0.0) || !std::isfinite(config.inlier_threshold)) fail("inlier_threshold", "> 0");
  if (config.max_iterations < 1) fail("max_iterations", ">= 1");
  if (!(config.confidence > 0.0 && config.confidence < 1.0)) fail("confidence", "in (0, 1)");
  if (!(config.edge_length_similarity >= 0.0 && config.edge_length_similarity < 1.0)) {
    fail("edge_length_similarity", "in [0, 1)");
  }
  if (config.refinement_iterations < 0) fail("refinement_iterations", ">= 0");
  if (config.min_inliers < 3) fail("min_inliers", ">= 3");
}

PoseEstimate solveRansac(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const RansacConfig& config) {
  validateConfig(config);
  validateCorrespondences(source, target, "solveRansac");
  const Eigen::Index count = source.cols();
  const auto total = static_cast<std::size_t>(count);
  if (count < 3) return failedEstimate(total, "too few correspondences (" + std::to_string(count) + " < 3)");
  if (!spansPlane(source))
    return failedEstimate(total, "degenerate geometry: source points are collinear or coincident");

  // Solve in a world frame shifted to the first target point so UTM offsets stay out of the fits.
  const Eigen::Vector3d offset = target.col(0);
  const Eigen::Matrix3Xd local_target = target.colwise() - offset;
  const double threshold = config.inlier_threshold;

  std::mt19937_64 rng(config.seed);
  Eigen::Isometry3d best_pose = Eigen::Isometry3d::Identity();
  std::size_t best_inliers = 0;
  long long needed = config.max_iterations;
  long long iteration = 0;
  for (; iteration < needed; ++iteration) {
    const std::array<Eigen::Index, 3> sample = drawSample(rng, count);
    Eigen::Matrix3d sample_source, sample_target;
    for (int k = 0; k < 3; ++k) {
      sample_source.col(k) = source.col(sample[k]);
      sample_target.col(k) = local_target.col(sample[k]);
    }
    if (!edgeLengthsAgree(sample_source, sample_target, config.edge_length_similarity)) continue;
    const RigidFit fit = fitRigid(sample_source, sample_target);
    if (fit.degenerate) continue;
    std::size_t inliers = countInliers(source, local_target, fit.pose, threshold);
    if (inliers <= best_inliers) continue;
    Eigen::Isometry3d pose = fit.pose;
    const Eigen::Isometry3d refined =
        refineOnInliers(source, local_target, pose, threshold, config.refinement_iterations);
    if (const std::size_t refined_inliers = countInliers(source, local_target, refined, threshold);
        refined_inliers >= inliers) {
      pose = refined;
      inliers = refined_inliers;
    }
    best_pose = pose;
    best_inliers = inliers;
    needed = std::max(iteration + 1, requiredIterations(static_cast<double>(inliers) / static_cast<double>(count),
                                                        config.confidence, config.max_iterations));
  }
  if (best_inliers == 0) {
    PoseEstimate failed =
        failedEstimate(total, "no sample passed the edge-length and collinearity checks with any inlier");
    failed.hypotheses = static_cast<std::size_t>(iteration);
    return failed;
  }
  PoseEstimate estimate = scoreFinalPose(source, local_target, best_pose, threshold, config.min_inliers);
  estimate.hypotheses = static_cast<std::size_t>(iteration);
  estimate.pose.pretranslate(offset);
  return estimate;
}

}  // namespace lightloc::localize
