// Degrading true scene coordinates for the oracle runs.
#include "lightloc/localize/oracle.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace lightloc::localize {

void validateOracle(const OracleOptions& options) {
  if (!std::isfinite(options.noise_sigma_m) || options.noise_sigma_m < 0.0) {
    throw InputError("--oracle-noise: the noise sigma must be a finite number >= 0 m, got " +
                     std::to_string(options.noise_sigma_m));
  }
  if (!(options.outlier_fraction >= 0.0 && options.outlier_fraction <= 1.0)) {
    throw InputError("--oracle-outliers: the outlier fraction must be in [0, 1], got " +
                     std::to_string(options.outlier_fraction));
  }
}

void degradeOracle(Eigen::Matrix3Xd& coordinates, const OracleOptions& options, uint64_t frame_key) {
  validateOracle(options);
  const Eigen::Index n = coordinates.cols();
  if (n == 0) return;
  // A splitmix-style mix so that neighbouring frame keys give unrelated streams.
  uint64_t z = options.seed + 0x9E3779B97F4A7C15ull * (frame_key + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  std::mt19937_64 rng(z ^ (z >> 31));
  if (options.constant) {
    const Eigen::Vector3d centre = coordinates.rowwise().mean();
    coordinates.colwise() = centre;
  }
  const auto outliers = static_cast<Eigen::Index>(std::llround(options.outlier_fraction * double(n)));
  if (outliers > 0 && n > 1) {
    std::vector<Eigen::Index> order(static_cast<size_t>(n));
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    std::shuffle(order.begin(), order.end(), rng);
    const Eigen::Matrix3Xd truth = coordinates;
    std::uniform_int_distribution<Eigen::Index> other(0, n - 2);
    for (Eigen::Index i = 0; i < outliers; ++i) {
      const Eigen::Index row = order[static_cast<size_t>(i)];
      Eigen::Index source = other(rng);
      if (source >= row) ++source;  // never the voxel's own coordinate
      coordinates.col(row) = truth.col(source);
    }
  }
  if (options.noise_sigma_m > 0.0) {
    std::normal_distribution<double> noise(0.0, options.noise_sigma_m);
    for (Eigen::Index c = 0; c < n; ++c)
      for (int k = 0; k < 3; ++k) coordinates(k, c) += noise(rng);
  }
}

}  // namespace lightloc::localize
