// Central finite differences (in double) around float inputs.
#include "tests/support/finite_difference.h"

#include <cmath>

namespace lightloc::test {

std::vector<double> numericGradient(const std::function<double(const std::vector<float>&)>& f,
                                    const std::vector<float>& x, double eps, const std::vector<size_t>& only) {
  std::vector<double> g(x.size(), 0.0);
  std::vector<float> xp = x;
  auto one = [&](size_t i) {
    const float orig = xp[i];
    xp[i] = static_cast<float>(orig + eps);
    const double fp = f(xp);
    xp[i] = static_cast<float>(orig - eps);
    const double fm = f(xp);
    xp[i] = orig;
    g[i] = (fp - fm) / (2.0 * eps);
  };
  if (only.empty()) {
    for (size_t i = 0; i < x.size(); ++i) one(i);
  } else {
    for (size_t i : only) one(i);
  }
  return g;
}

bool gradientsMatch(const std::vector<float>& analytic, const std::vector<double>& numeric, double rtol, double atol,
                    size_t* worst, const std::vector<size_t>& only) {
  if (analytic.size() != numeric.size()) return false;
  bool ok = true;
  double worst_ratio = -1.0;
  auto check = [&](size_t i) {
    const double err = std::abs(double(analytic[i]) - numeric[i]);
    const double ratio = err / (atol + rtol * std::abs(numeric[i]));
    if (!(ratio <= 1.0)) ok = false;
    if (std::isnan(ratio) || ratio > worst_ratio) {
      worst_ratio = std::isnan(ratio) ? INFINITY : ratio;
      if (worst) *worst = i;
    }
  };
  if (only.empty()) {
    for (size_t i = 0; i < analytic.size(); ++i) check(i);
  } else {
    for (size_t i : only) check(i);
  }
  return ok;
}

double weightedSum(const std::vector<float>& y, const std::vector<float>& w) {
  double s = 0.0;
  for (size_t i = 0; i < y.size(); ++i) s += double(y[i]) * double(w[i]);
  return s;
}

}  // namespace lightloc::test
