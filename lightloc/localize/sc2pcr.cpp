// SC2-PCR as the LightLoc reference runs it (docs/solvers.md): first-order compatibility graph,
// leading eigenvector, NMS seeds, second-order compatibility, two-stage consensus sets, weighted
// SVD per seed, most-inliers hypothesis. The O(N^2) work is confined to the capped subset.
#include "lightloc/localize/sc2pcr.h"

#include "base/error.h"
#include "lightloc/localize/rigid_fit.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace lightloc::localize {
namespace {

// N x N 0/1 relation stored as bit rows, so that the second-order count (TIGHT[s,:] @ TIGHT)[j]
// is a popcount of two ANDed rows: exact, and ~64x less work than a dense matrix product.
class BitMatrix {
 public:
  explicit BitMatrix(Eigen::Index size)
      : words_((static_cast<std::size_t>(size) + 63) / 64), bits_(static_cast<std::size_t>(size) * words_, 0) {}
  void set(Eigen::Index row, Eigen::Index col) {
    bits_[static_cast<std::size_t>(row) * words_ + static_cast<std::size_t>(col) / 64] |= std::uint64_t{1}
                                                                                          << (col % 64);
  }
  bool test(Eigen::Index row, Eigen::Index col) const {
    return (bits_[static_cast<std::size_t>(row) * words_ + static_cast<std::size_t>(col) / 64] >> (col % 64)) & 1u;
  }
  // Number of k with (row_a, k) and (row_b, k) both set. The hot loop of SC2-PCR: without the
  // POPCNT instruction (not in baseline x86-64) std::popcount is a library call, so GCC builds a
  // POPCNT clone too and picks one at load time.
#if defined(__GNUC__) && defined(__x86_64__)
  __attribute__((target_clones("popcnt", "default")))
#endif
  int commonCount(Eigen::Index row_a, Eigen::Index row_b) const {
    const std::uint64_t* a = &bits_[static_cast<std::size_t>(row_a) * words_];
    const std::uint64_t* b = &bits_[static_cast<std::size_t>(row_b) * words_];
    int count = 0;
    for (std::size_t w = 0; w < words_; ++w) count += std::popcount(a[w] & b[w]);
    return count;
  }

 private:
  std::size_t words_;
  std::vector<std::uint64_t> bits_;
};

// The first-order compatibility of every pair: soft SC (for the eigenvector; only its lower
// triangle is stored, the matrix is symmetric), HARD (X < d) and TIGHT (X < d/2) relations, and
// the source-space neighbours within the NMS radius.
struct CompatibilityGraph {
  Eigen::MatrixXd soft_lower;
  BitMatrix hard;
  BitMatrix tight;
  std::vector<std::vector<Eigen::Index>> nms_neighbours;
};

CompatibilityGraph buildGraph(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                              const Sc2PcrConfig& config) {
  const Eigen::Index n = source.cols();
  CompatibilityGraph graph{Eigen::MatrixXd(n, n), BitMatrix(n), BitMatrix(n),
                           std::vector<std::vector<Eigen::Index>>(n)};
  const double d = config.compatibility_threshold;
  for (Eigen::Index i = 0; i < n; ++i) {
    graph.soft_lower(i, i) = 1.0;  // X_ii = 0
    graph.hard.set(i, i);
    graph.tight.set(i, i);
    const Eigen::Index rest = n - i - 1;  // pairs (j, i) with j > i
    if (rest == 0) break;
    const Eigen::ArrayXd source_length =
        (source.rightCols(rest).colwise() - source.col(i)).colwise().norm().transpose().array();
    const Eigen::ArrayXd target_length =
        (target.rightCols(rest).colwise() - target.col(i)).colwise().norm().transpose().array();
    const Eigen::ArrayXd length_difference = (source_length - target_length).abs();
    graph.soft_lower.col(i).tail(rest) = (1.0 - length_difference.square() / (d * d)).max(0.0).matrix();
    for (Eigen::Index k = 0; k < rest; ++k) {
      const Eigen::Index j = i + 1 + k;
      if (length_difference(k) < d) {
        graph.hard.set(i, j);
        graph.hard.set(j, i);
      }
      if (length_difference(k) < d / 2) {
        graph.tight.set(i, j);
        graph.tight.set(j, i);
      }
      if (source_length(k) < config.nms_radius) {
        graph.nms_neighbours[i].push_back(j);
        graph.nms_neighbours[j].push_back(i);
      }
    }
  }
  return graph;
}

// Power iteration from the all-ones vector with the reference's normalisation (||v|| + 1e-6) and
// early stop (torch.allclose defaults: atol 1e-8, rtol 1e-5). `Matrix` is a dense matrix or a
// self-adjoint view of one.
template <typename Matrix>
Eigen::VectorXd leadingEigenvector(const Matrix& matrix, Eigen::Index size, int iterations) {
  Eigen::VectorXd previous = Eigen::VectorXd::Ones(size);
  Eigen::VectorXd current = previous;
  for (int k = 0; k < iterations; ++k) {
    current.noalias() = matrix * previous;
    current /= current.norm() + 1e-6;
    if (((current - previous).array().abs() <= 1e-8 + 1e-5 * previous.array().abs()).all()) break;
    previous = current;
  }
  return current;
}

// Indices of the `k` largest scores, largest first; ties go to the lower index so that the
// result does not depend on the sort implementation.
std::vector<Eigen::Index> topK(const std::vector<double>& scores, std::size_t k) {
  std::vector<Eigen::Index> order(scores.size());
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  k = std::min(k, order.size());
  std::partial_sort(
      order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k), order.end(),
      [&](Eigen::Index a, Eigen::Index b) { return scores[a] > scores[b] || (scores[a] == scores[b] && a < b); });
  order.resize(k);
  return order;
}

// Seeds: local maxima of the confidence within nms_radius (source frame), ranked by confidence;
// like the reference, non-maxima (score 0) fill up the list when there are too few maxima.
std::vector<Eigen::Index> pickSeeds(const Eigen::VectorXd& confidence, const CompatibilityGraph& graph,
                                    std::size_t count) {
  std::vector<double> local_max_score(static_cast<std::size_t>(confidence.size()));
  for (Eigen::Index i = 0; i < confidence.size(); ++i) {
    const bool is_max = std::all_of(graph.nms_neighbours[i].begin(), graph.nms_neighbours[i].end(),
                                    [&](Eigen::Index j) { return confidence(i) >= confidence(j); });
    local_max_score[static_cast<std::size_t>(i)] = is_max ? confidence(i) : 0.0;
  }
  return topK(local_max_score, count);
}

double lengthDifference(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, Eigen::Index a,
                        Eigen::Index b) {
  return std::abs((source.col(a) - source.col(b)).norm() - (target.col(a) - target.col(b)).norm());
}

// One hypothesis per seed: the k1 correspondences with the highest second-order compatibility
// with the seed, narrowed to the k2 most consistent with its top member, fitted by weighted SVD
// with weights from the leading eigenvector of their soft compatibility.
RigidFit seedHypothesis(Eigen::Index seed, const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                        const CompatibilityGraph& graph, int k1, int k2, const Sc2PcrConfig& config) {
  const Eigen::Index n = source.cols();
  std::vector<double> second_order(static_cast<std::size_t>(n), 0.0);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (graph.hard.test(seed, j)) second_order[static_cast<std::size_t>(j)] = graph.tight.commonCount(seed, j);
  }
  const std::vector<Eigen::Index> first_stage = topK(second_order, static_cast<std::size_t>(k1));

  const double d = config.compatibility_threshold;
  std::vector<double> local_score(first_stage.size(), 0.0);
  for (std::size_t l = 0; l < first_stage.size(); ++l) {
    if (lengthDifference(source, target, first_stage[0], first_stage[l]) >= d) continue;
    for (std::size_t m = 0; m < first_stage.size(); ++m) {
      if (lengthDifference(source, target, first_stage[l], first_stage[m]) < d) local_score[m] += 1.0;
    }
  }
  const std::vector<Eigen::Index> second_positions = topK(local_score, static_cast<std::size_t>(k2));

  const auto size = static_cast<Eigen::Index>(second_positions.size());
  Eigen::Matrix3Xd set_source(3, size), set_target(3, size);
  for (Eigen::Index a = 0; a < size; ++a) {
    set_source.col(a) = source.col(first_stage[static_cast<std::size_t>(second_positions[a])]);
    set_target.col(a) = target.col(first_stage[static_cast<std::size_t>(second_positions[a])]);
  }
  Eigen::MatrixXd soft = Eigen::MatrixXd::Zero(size, size);
  for (Eigen::Index a = 0; a < size; ++a) {
    for (Eigen::Index b = 0; b < size; ++b) {
      if (a == b) continue;
      const double x = lengthDifference(set_source, set_target, a, b);
      soft(a, b) = std::max(0.0, 1.0 - x * x / (d * d));
    }
  }
  Eigen::VectorXd weights = leadingEigenvector(soft, size, config.power_iterations);
  weights /= weights.sum() + 1e-6;
  return fitRigid(set_source, set_target, weights);
}

std::vector<Eigen::Index> subsetColumns(Eigen::Index count, const Sc2PcrConfig& config) {
  std::vector<Eigen::Index> columns(static_cast<std::size_t>(count));
  std::iota(columns.begin(), columns.end(), Eigen::Index{0});
  if (static_cast<std::size_t>(count) <= config.max_correspondences) return columns;
  if (config.subset == CorrespondenceSubset::kRandom) {
    std::mt19937_64 rng(config.seed);
    for (std::size_t k = 0; k < config.max_correspondences; ++k) {  // partial Fisher-Yates
      std::uniform_int_distribution<std::size_t> pick(k, columns.size() - 1);
      std::swap(columns[k], columns[pick(rng)]);
    }
    columns.resize(config.max_correspondences);
    std::sort(columns.begin(), columns.end());
  } else {
    columns.resize(config.max_correspondences);
  }
  return columns;
}

struct ScoredPose {
  Eigen::Isometry3d pose;
  std::size_t inliers = 0;
};

bool separated(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const Sc2PcrConfig& config) {
  const double shift = (a.translation() - b.translation()).norm();
  const double turn_deg = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / EIGEN_PI;
  return shift >= config.alternative_separation_m || turn_deg >= config.alternative_separation_deg;
}

// The runners-up in inlier order (ties: seed order), each separated from `best` and the ones kept.
std::vector<Eigen::Isometry3d> distinctRunnersUp(std::vector<ScoredPose> scored, const Eigen::Isometry3d& best,
                                                 const Sc2PcrConfig& config) {
  std::stable_sort(scored.begin(), scored.end(),
                   [](const ScoredPose& a, const ScoredPose& b) { return a.inliers > b.inliers; });
  std::vector<Eigen::Isometry3d> kept;
  for (const ScoredPose& candidate : scored) {
    if (kept.size() >= config.alternatives || candidate.inliers < config.min_inliers) break;
    if (!separated(candidate.pose, best, config)) continue;
    const bool apart = std::all_of(kept.begin(), kept.end(),
                                   [&](const Eigen::Isometry3d& k) { return separated(candidate.pose, k, config); });
    if (apart) kept.push_back(candidate.pose);
  }
  return kept;
}

}  // namespace

void validateConfig(const Sc2PcrConfig& config) {
  auto fail = [](const std::string& field, const std::string& rule) {
    throw InputError("Sc2PcrConfig." + field + " must be " + rule);
  };
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(config.inlier_threshold)) fail("inlier_threshold", "> 0");
  if (!positive(config.compatibility_threshold)) fail("compatibility_threshold", "> 0");
  if (config.power_iterations < 1) fail("power_iterations", ">= 1");
  if (!(config.seed_ratio > 0.0 && config.seed_ratio <= 1.0)) fail("seed_ratio", "in (0, 1]");
  if (!(config.nms_radius >= 0.0) || !std::isfinite(config.nms_radius)) fail("nms_radius", ">= 0");
  if (config.max_correspondences < 3) fail("max_correspondences", ">= 3");
  if (config.k1 < 3) fail("k1", ">= 3");
  if (config.k2 < 3 || config.k2 > config.k1) fail("k2", "in [3, k1]");
  if (config.refinement_iterations < 0) fail("refinement_iterations", ">= 0");
  if (!positive(config.refinement_threshold)) fail("refinement_threshold", "> 0");
  if (config.min_inliers < 3) fail("min_inliers", ">= 3");
  if (config.alternatives > 1000) fail("alternatives", "<= 1000");
  if (!(config.alternative_separation_m >= 0.0) || !std::isfinite(config.alternative_separation_m)) {
    fail("alternative_separation_m", ">= 0");
  }
  if (!(config.alternative_separation_deg >= 0.0 && config.alternative_separation_deg <= 180.0)) {
    fail("alternative_separation_deg", "in [0, 180]");
  }
}

PoseEstimate solveSc2Pcr(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const Sc2PcrConfig& config) {
  validateConfig(config);
  validateCorrespondences(source, target, "solveSc2Pcr");
  const auto total = static_cast<std::size_t>(source.cols());
  if (total < 3) return failedEstimate(total, "too few correspondences (" + std::to_string(total) + " < 3)");
  if (!spansPlane(source))
    return failedEstimate(total, "degenerate geometry: source points are collinear or coincident");

  // Solve in a world frame shifted to the first target point so UTM offsets stay out of the fits.
  const Eigen::Vector3d offset = target.col(0);
  const Eigen::Matrix3Xd local_target = target.colwise() - offset;
  const std::vector<Eigen::Index> columns = subsetColumns(source.cols(), config);
  const auto n = static_cast<Eigen::Index>(columns.size());
  Eigen::Matrix3Xd subset_source(3, n), subset_target(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    subset_source.col(k) = source.col(columns[static_cast<std::size_t>(k)]);
    subset_target.col(k) = local_target.col(columns[static_cast<std::size_t>(k)]);
  }

  const CompatibilityGraph graph = buildGraph(subset_source, subset_target, config);
  const Eigen::VectorXd confidence =
      leadingEigenvector(graph.soft_lower.selfadjointView<Eigen::Lower>(), n, config.power_iterations);
  const auto seed_count =
      std::max<std::size_t>(1, static_cast<std::size_t>(static_cast<double>(n) * config.seed_ratio));
  const std::vector<Eigen::Index> seeds = pickSeeds(confidence, graph, seed_count);
  // The reference falls back to 4/4 when N < k1; we also never ask for more than N.
  const bool small = n < config.k1;
  const int k1 = small ? static_cast<int>(std::min<Eigen::Index>(4, n)) : config.k1;
  const int k2 = small ? k1 : config.k2;

  Eigen::Isometry3d best_pose = Eigen::Isometry3d::Identity();
  std::size_t best_inliers = 0;
  bool have_hypothesis = false;
  std::vector<ScoredPose> scored;
  for (const Eigen::Index seed : seeds) {
    const RigidFit fit = seedHypothesis(seed, subset_source, subset_target, graph, k1, k2, config);
    if (fit.degenerate) continue;
    const std::size_t inliers = countInliers(subset_source, subset_target, fit.pose, config.inlier_threshold);
    if (config.alternatives > 0) scored.push_back({fit.pose, inliers});
    if (!have_hypothesis || inliers > best_inliers) {
      best_pose = fit.pose;
      best_inliers = inliers;
      have_hypothesis = true;
    }
  }
  if (!have_hypothesis) {
    PoseEstimate failed = failedEstimate(total, "degenerate geometry: every consensus set is collinear");
    failed.hypotheses = seeds.size();
    return failed;
  }
  if (config.refinement_iterations > 0) {
    best_pose =
        refineOnInliers(source, local_target, best_pose, config.refinement_threshold, config.refinement_iterations);
  }
  PoseEstimate estimate = scoreFinalPose(source, local_target, best_pose, config.inlier_threshold, config.min_inliers);
  estimate.hypotheses = seeds.size();
  if (estimate.ok && config.alternatives > 0) {
    estimate.alternatives = distinctRunnersUp(std::move(scored), best_pose, config);
    for (Eigen::Isometry3d& alternative : estimate.alternatives) alternative.pretranslate(offset);
  }
  estimate.pose.pretranslate(offset);
  return estimate;
}

}  // namespace lightloc::localize
