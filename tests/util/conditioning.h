// Comparing the outputs of an ill-conditioned reference function (the official output round
// trip: unnormalize, 6D -> axis-angle -> 6D) with a tolerance that accounts for its conditioning.
//
// Why: on some 6D rows of the random tiny golden models (near-parallel 6D vectors, rotations near
// 180 degrees) the official function itself moves an output by ~2e-4 when its input moves by
// 1e-7, so an upstream difference far inside 1e-4 (ours: <= 1e-6 on samples) can show up as
// more than 1e-4 after it, in any implementation that is not bitwise equal upstream.
// How: probe f at the golden input x with kPatterns random-sign perturbations of size delta (the
// observed upstream error); s_i = max |f(x + p) - f(x)|_i is element i's sensitivity. Element i
// must be within tol + kMargin * s_i. Elements with s_i <= kWellConditioned are the plain
// comparison; the report prints their error and how many elements the allowance matters for.
#ifndef LODGE_TESTS_UTIL_CONDITIONING_H_
#define LODGE_TESTS_UTIL_CONDITIONING_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/base/npy.h"

namespace lodge::testing {

inline constexpr int kPatterns = 8;
inline constexpr double kMargin = 2.0;
inline constexpr double kWellConditioned = 1e-5;

// x + delta * (random signs), kPatterns of them (fixed seed).
std::vector<std::vector<float>> SignPerturbations(const std::vector<float>& x, double delta);

// Per element, the largest |image - at| over the perturbations' images.
std::vector<double> Response(const std::vector<float>& at, const std::vector<std::vector<float>>& images);

// s_i of f at x for probes of size delta (f maps an input array to an output array).
std::vector<double> Sensitivity(const std::function<std::vector<float>(std::vector<float>)>& f,
                                const std::vector<float>& x, double delta);

// gtest expectations: every |actual_i - golden_i| <= tol + kMargin * sensitivity_i, and the
// elements with sensitivity <= kWellConditioned within tol. Prints the observed errors and the
// number of elements whose sensitivity exceeds what tol allows.
void ExpectConditionedClose(const std::string& what, const float* actual, const float* golden, int64_t n,
                            const std::vector<double>& sensitivity, double tol);
inline void ExpectConditionedClose(const std::string& what, const float* actual, const NpyArray& golden,
                                   const std::vector<double>& sensitivity, double tol) {
  ExpectConditionedClose(what, actual, golden.data<float>(), golden.num_elements(), sensitivity, tol);
}

}  // namespace lodge::testing

#endif  // LODGE_TESTS_UTIL_CONDITIONING_H_
