// K-means: greedy k-means++ seeding and Lloyd iterations, following sklearn's KMeans (the
// released LightLoc code calls KMeans(n_clusters=k, random_state=0) with default settings).
#include "lightloc/train/kmeans.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

namespace lightloc::train {
namespace {

using Points = std::vector<Eigen::Vector3d>;

void validate(const Points& points, int k, const KMeansOptions& options) {
  const std::string where = "kmeans(" + options.what + "): ";
  if (k <= 0) throw InputError(where + "number of clusters k = " + std::to_string(k) + " must be positive");
  if (static_cast<std::size_t>(k) > points.size()) {
    throw InputError(where + "number of clusters k = " + std::to_string(k) + " exceeds the number of points (" +
                     std::to_string(points.size()) + ")");
  }
  if (options.max_iter < 1) throw InputError(where + "max_iter must be >= 1");
  if (options.n_init < 1) throw InputError(where + "n_init must be >= 1");
  if (!(options.tol >= 0.0) || !std::isfinite(options.tol)) throw InputError(where + "tol must be finite and >= 0");
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) throw InputError(where + "point " + std::to_string(i) + " is not finite");
  }
}

// Index of the nearest centre and its squared distance, in 3-D; the lowest index wins ties.
std::pair<int, double> nearest3d(const Points& centres, const Eigen::Vector3d& p) {
  int best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int c = 0; c < static_cast<int>(centres.size()); ++c) {
    const double d2 = (centres[c] - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = c;
    }
  }
  return {best, best_d2};
}

// Greedy k-means++ (Arthur & Vassilvitskii, with sklearn's 2 + log(k) local trials per centre):
// each new centre is the best of several D^2-weighted draws, which makes bad seeds rare.
Points seedPlusPlus(const Points& x, int k, std::mt19937_64& rng) {
  const std::size_t n = x.size();
  const int trials = 2 + static_cast<int>(std::log(static_cast<double>(k)));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Points centres;
  centres.reserve(k);
  centres.push_back(x[std::uniform_int_distribution<std::size_t>(0, n - 1)(rng)]);

  std::vector<double> closest(n), cumulative(n), candidate(n), best_candidate(n);
  for (std::size_t i = 0; i < n; ++i) closest[i] = (x[i] - centres[0]).squaredNorm();
  for (int c = 1; c < k; ++c) {
    std::partial_sum(closest.begin(), closest.end(), cumulative.begin());
    const double potential = cumulative.back();
    double best_potential = std::numeric_limits<double>::infinity();
    std::size_t best_id = 0;
    for (int t = 0; t < trials; ++t) {
      // upper_bound lands on a point with positive weight whenever potential > 0.
      const double r = unit(rng) * potential;
      std::size_t id = std::upper_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin();
      id = std::min(id, n - 1);
      double candidate_potential = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        candidate[i] = std::min(closest[i], (x[i] - x[id]).squaredNorm());
        candidate_potential += candidate[i];
      }
      if (candidate_potential < best_potential) {
        best_potential = candidate_potential;
        best_id = id;
        best_candidate.swap(candidate);
      }
    }
    centres.push_back(x[best_id]);
    closest.swap(best_candidate);
    best_candidate.resize(n);
  }
  return centres;
}

struct Fit {
  Points centres;
  std::vector<int> labels;
  double inertia = 0.0;
};

// Assigns every point to its nearest centre; returns the inertia and fills the squared distances.
double assign(const Points& x, const Points& centres, std::vector<int>& labels, std::vector<double>& d2) {
  double inertia = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto [c, dist] = nearest3d(centres, x[i]);
    labels[i] = c;
    d2[i] = dist;
    inertia += dist;
  }
  return inertia;
}

// Recomputes the centres as member means. A cluster left empty takes over the point farthest from
// its centre (as sklearn does) so that k distinct clusters survive whenever the data allows.
Points updateCentres(const Points& x, int k, std::vector<int>& labels, const std::vector<double>& d2) {
  std::vector<Eigen::Vector3d> sums(k, Eigen::Vector3d::Zero());
  std::vector<int> counts(k, 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    sums[labels[i]] += x[i];
    ++counts[labels[i]];
  }
  std::vector<int> empty;
  for (int c = 0; c < k; ++c) {
    if (counts[c] == 0) empty.push_back(c);
  }
  if (!empty.empty()) {
    std::vector<std::size_t> order(x.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return d2[a] > d2[b]; });
    std::size_t next = 0;
    for (int c : empty) {
      // Only points that are not a cluster's sole member (and lie off their centre) can move.
      while (next < order.size() && (d2[order[next]] <= 0.0 || counts[labels[order[next]]] <= 1)) ++next;
      if (next == order.size()) break;
      const std::size_t i = order[next++];
      sums[labels[i]] -= x[i];
      --counts[labels[i]];
      labels[i] = c;
      sums[c] = x[i];
      counts[c] = 1;
    }
  }
  Points centres(k, Eigen::Vector3d::Zero());
  for (int c = 0; c < k; ++c) {
    if (counts[c] > 0) centres[c] = sums[c] / counts[c];
  }
  return centres;
}

// Lloyd iterations from `centres` until the labels stop changing, the centre shift drops below
// `tol_abs`, or max_iter is reached; the final labels always match the final centres.
Fit lloyd(const Points& x, Points centres, int max_iter, double tol_abs) {
  const int k = static_cast<int>(centres.size());
  std::vector<int> labels(x.size(), -1), previous(x.size(), -1);
  std::vector<double> d2(x.size());
  bool strict = false;
  for (int it = 0; it < max_iter; ++it) {
    assign(x, centres, labels, d2);
    if (labels == previous) {
      strict = true;
      break;
    }
    Points updated = updateCentres(x, k, labels, d2);
    double shift = 0.0;
    for (int c = 0; c < k; ++c) shift += (updated[c] - centres[c]).squaredNorm();
    centres.swap(updated);
    previous = labels;
    if (shift <= tol_abs) break;
  }
  Fit fit;
  fit.labels.resize(x.size());
  fit.inertia = strict ? std::accumulate(d2.begin(), d2.end(), 0.0) : assign(x, centres, fit.labels, d2);
  if (strict) fit.labels = labels;
  fit.centres = std::move(centres);
  return fit;
}

double squaredDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, LabelMetric metric) {
  return metric == LabelMetric::kXY ? (a.head<2>() - b.head<2>()).squaredNorm() : (a - b).squaredNorm();
}

}  // namespace

int nearestCentre(const Eigen::MatrixX3d& centres, const Eigen::Vector3d& point, LabelMetric metric) {
  if (centres.rows() == 0) throw InputError("nearestCentre: no centres");
  int best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int c = 0; c < centres.rows(); ++c) {
    const double d2 = squaredDistance(centres.row(c).transpose(), point, metric);
    if (d2 < best_d2) {
      best_d2 = d2;
      best = c;
    }
  }
  return best;
}

std::vector<int> assignLabels(const Eigen::MatrixX3d& centres, const std::vector<Eigen::Vector3d>& points,
                              LabelMetric metric) {
  std::vector<int> labels(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) labels[i] = nearestCentre(centres, points[i], metric);
  return labels;
}

Clustering kmeans(const std::vector<Eigen::Vector3d>& points, int k, const KMeansOptions& options) {
  validate(points, k, options);
  // Centring first keeps UTM-sized coordinates from eating the precision of squared distances.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Points x(points.size());
  Eigen::Vector3d variance = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    x[i] = points[i] - mean;
    variance += x[i].cwiseAbs2();
  }
  variance /= static_cast<double>(points.size());
  const double tol_abs = options.tol * variance.mean();

  std::mt19937_64 rng(options.seed);
  Fit best;
  best.inertia = std::numeric_limits<double>::infinity();
  for (int run = 0; run < options.n_init; ++run) {
    Fit fit = lloyd(x, seedPlusPlus(x, k, rng), options.max_iter, tol_abs);
    if (fit.inertia < best.inertia) best = std::move(fit);
  }

  Clustering result;
  result.centres.resize(k, 3);
  for (int c = 0; c < k; ++c) result.centres.row(c) = (best.centres[c] + mean).transpose();
  result.inertia = best.inertia;
  if (options.label_metric == LabelMetric::kXYZ) {
    result.labels = std::move(best.labels);
  } else {
    Eigen::MatrixX3d centred(k, 3);
    for (int c = 0; c < k; ++c) centred.row(c) = best.centres[c].transpose();
    result.labels = assignLabels(centred, x, options.label_metric);
  }
  return result;
}

}  // namespace lightloc::train
