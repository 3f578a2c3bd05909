// Comparing the outputs of an ill-conditioned reference function (the official output round
// trip: unnormalize, 6D -> axis-angle -> 6D) with a tolerance that accounts for its conditioning.
//
// Why: on some 6D rows of the random tiny golden models the official function itself moves an
// output by ~2e-4 when its input moves by 1e-7: near-parallel 6D vectors (Gram-Schmidt), and
// pytorch3d 0.3.0's matrix_to_quaternion taking sqrt(max(0, .)) of a vanishing component (a
// one-sided cliff: the golden input sits at 0, a 1e-7 move makes it ~1e-4). So an upstream
// difference far inside 1e-4 (ours: <= 1e-6 on samples) can show up as more than 1e-4 after it,
// in any implementation that is not bitwise equal upstream.
// How: probe f at the golden input x with the corners of the cube |p_i| <= delta, delta the
// observed upstream error (our input lies inside that cube): the round trip acts on each 6D
// block (and each other dim) separately, so 64 patterns -- pattern k gives component c of every
// block the sign of bit c of k -- visit every corner of every block's cube. A linear function,
// and a cliff sqrt(max(0, a + g.p)), is largest at a corner, so s_i = max over the corners of
// |f(x + p) - f(x)|_i bounds, to first order, how far element i can move. Element i must be
// within tol + kMargin * s_i. Elements with s_i <= kWellConditioned are held to the plain
// tolerance; the report prints their error and how many elements the allowance matters for.
#ifndef LODGE_TESTS_UTIL_CONDITIONING_H_
#define LODGE_TESTS_UTIL_CONDITIONING_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/base/npy.h"

namespace lodge::testing {

inline constexpr int kRowWidth = 139;  // motion rows: [contact 4 | root 3 | 22 x 6D]
inline constexpr int kFirstBlock = 7;
inline constexpr int kBlock = 6;
inline constexpr int kPatterns = 1 << kBlock;
inline constexpr double kMargin = 2.0;
inline constexpr double kWellConditioned = 1e-5;

// The kPatterns corner perturbations x + p of (rows, kRowWidth) x: element (r, c) gets sign bit
// ((c - kFirstBlock) mod kBlock) of the pattern number (c < kFirstBlock: bit c mod kBlock).
std::vector<std::vector<float>> CornerPerturbations(const std::vector<float>& x, double delta);

// Per element, the largest |image - at| over the perturbations' images.
std::vector<double> Response(const std::vector<float>& at,
                             const std::vector<std::vector<float>>& images);

// s_i of f at x for probes of size delta (f maps an input array to an output array).
std::vector<double> Sensitivity(const std::function<std::vector<float>(std::vector<float>)>& f,
                                const std::vector<float>& x, double delta);

// gtest expectations: every |actual_i - golden_i| <= tol + kMargin * sensitivity_i, and the
// elements with sensitivity <= kWellConditioned within tol. Prints the observed errors and the
// number of elements whose sensitivity exceeds what tol allows.
void ExpectConditionedClose(const std::string& what, const float* actual, const float* golden,
                            int64_t n, const std::vector<double>& sensitivity, double tol);
inline void ExpectConditionedClose(const std::string& what, const float* actual,
                                   const NpyArray& golden, const std::vector<double>& sensitivity,
                                   double tol) {
  ExpectConditionedClose(what, actual, golden.data<float>(), golden.num_elements(), sensitivity,
                         tol);
}

}  // namespace lodge::testing

#endif  // LODGE_TESTS_UTIL_CONDITIONING_H_
