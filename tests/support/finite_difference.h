// Central finite differences for gradient tests of operators with a backward pass.
#pragma once

#include <functional>
#include <vector>

namespace lightloc::test {

// d f / d x_i by central differences, for every i (or the indices in `only` when not empty).
// `f` evaluates the scalar loss at a perturbed input (typically running the GPU forward).
std::vector<double> numericGradient(const std::function<double(const std::vector<float>&)>& f,
                                    const std::vector<float>& x, double eps = 1e-2,
                                    const std::vector<size_t>& only = {});

// Compares an analytic gradient with a numeric one: true when every checked element satisfies
// |a - n| <= atol + rtol * |n|; `worst` receives the index of the largest violation.
bool gradientsMatch(const std::vector<float>& analytic, const std::vector<double>& numeric, double rtol, double atol,
                    size_t* worst = nullptr, const std::vector<size_t>& only = {});

// sum_i w_i * y_i: a scalar loss with random weights w, whose gradient w.r.t. y is w.
double weightedSum(const std::vector<float>& y, const std::vector<float>& w);

}  // namespace lightloc::test
