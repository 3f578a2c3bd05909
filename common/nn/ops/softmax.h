// Row-wise softmax of attention scores, in place (torch's order of operations):
//   p_j = exp(x_j - max_i x_i) * (1 / sum_j exp(x_j - max_i x_i))
// on `rows` rows of `cols` floats, row r at x + r * ld.
//
// Hand-written (no Debian library offers a softmax with a fixed, ISA-independent result; Eigen's
// vectorized exp gives different bits at each vector width and on unaligned row starts). The
// kernel (softmax_lanes.inc) works on 16-float lanes (GCC vector extensions, lowered to SSE,
// AVX2 or AVX-512 ops), compiled once per SIMD level and picked at run time
// (common/base/simd.h, LODGE_MAX_SIMD). Every operation is lane-wise and the row sum combines
// the 16 lane sums in a fixed tree, with -ffp-contract=off, so every level gives the same bits.
// The few steps done by one instruction of a level (round to even, scale by 2^n, the bf16
// conversion of AVX512-BF16) compute the same IEEE results (softmax_lanes.inc says why).
//
// exp: Cephes expf (range reduction x = n ln2 + r with ln2 in two parts, degree-5 polynomial,
// 2^n from the exponent bits): within 2 ulp of the true exp on [-87, 0], each probability
// within 8 ulp of the formula in double (tests/nn/nn_ops_test.cc: Softmax.MatchesFormula);
// inputs below -87 give 0 (exp < 1.7e-38, below float resolution next
// to the row's largest term, exp(0) = 1). The softmax inputs x - max are <= 0.
// Stateless and thread-safe; no heap allocation.
//
// The same file holds the bf16 rounding of activations (gemm.h ConvertToBf16), compiled per
// SIMD level the same way: integer operations only, so every level gives the same bits, and
// ExpRowsToBf16, the unnormalised softmax of attention in bf16 precision, whose exponentials
// go straight to bf16 (same bits at every level too).
//
// ExpRowsToBf16's exp is 2^(x log2 e) = 2^n * P(f), n = round(x log2 e), P the degree-4
// interpolant of 2^f on [-1/2, 1/2] at the Chebyshev nodes (max relative error 3.5e-6, far
// below the 2^-8 of the bf16 rounding its results get; 2^0 = 1 exactly), inputs below -87
// giving 0 as above. Against Cephes' degree 5 with the two-part ln2 it is 15 vector operations
// per 16 floats instead of 24; measured with the unnormalised pass, 8 heads x 256 x 256 on 1
// thread: 0.41 -> 0.27 ns per element (0.43 for SoftmaxRows + bf16 rounding before).
#ifndef LODGE_COMMON_NN_OPS_SOFTMAX_H_
#define LODGE_COMMON_NN_OPS_SOFTMAX_H_

#include <cstdint>

#include "common/base/simd.h"
#include "common/nn/ops/gemm.h"

namespace lodge::nn::ops {

// Rows are processed in blocks of this many floats (the sum lanes).
inline constexpr int64_t kSoftmaxLanes = 16;
// cols rounded up to whole blocks: the leading dimension RowPadding::kScratch needs.
constexpr int64_t SoftmaxPaddedCols(int64_t cols) {
  return (cols + kSoftmaxLanes - 1) / kSoftmaxLanes * kSoftmaxLanes;
}

// kScratch: columns [cols, SoftmaxPaddedCols(cols)) of every row of x (and of out) are the
// caller's scratch: the kernel fills them with -inf (so they end as 0, and 0 in out) and runs
// the row as whole blocks, without the scalar tail. ld (and ldo) must leave room for them.
// The probabilities in [0, cols) are the same bits either way.
enum class RowPadding { kNone, kScratch };

void SoftmaxRows(float* x, int64_t ld, int64_t rows, int64_t cols,
                 RowPadding padding = RowPadding::kNone);
// The unnormalised form for attention in bf16 precision (ops/attention.h): row r's exponentials
// exp((x_j - max) * scale) (scale > 0: the softmax of scale * x; attention's 1 / sqrt(dh))
// rounded to bf16 into out + r * ldo, and inv_sum[r] = 1 / their sum (the fp32 exponentials,
// SoftmaxRows' lane tree), so that P V = (out V) * inv_sum row by row. x is read only (but for
// the pad columns of kScratch): two passes over the scores (max, then exp and sum), no fp32
// store of the exponentials and no normalising pass.
void ExpRowsToBf16(float* x, int64_t ld, int64_t rows, int64_t cols, float scale, Bf16* out,
                   int64_t ldo, float* inv_sum, RowPadding padding = RowPadding::kNone);

// The copy compiled for `level` (for the tests of bit-identity between levels); level must not
// exceed the CPU's (ActiveSimdLevel()).
void SoftmaxRowsAtLevel(SimdLevel level, float* x, int64_t ld, int64_t rows, int64_t cols,
                        RowPadding padding = RowPadding::kNone);
void ExpRowsToBf16AtLevel(SimdLevel level, float* x, int64_t ld, int64_t rows, int64_t cols,
                          float scale, Bf16* out, int64_t ldo, float* inv_sum,
                          RowPadding padding = RowPadding::kNone);
void ConvertToBf16AtLevel(SimdLevel level, const float* x, int64_t n, Bf16* out);

// out[i] = bf16(x[i] * scale): the float product, then ConvertToBf16's rounding.
void ConvertScaledToBf16(const float* x, int64_t n, float scale, Bf16* out);
// Row r (of `rows`, cols each): out[r * ldo + j] = bf16(x[r * ldx + j] * scale[r]), the same
// rounding (attention's normalisation, ops/attention.h).
void ConvertScaledRowsToBf16(const float* x, int64_t ldx, int64_t rows, int64_t cols,
                             const float* scale, Bf16* out, int64_t ldo);
void ConvertScaledToBf16AtLevel(SimdLevel level, const float* x, int64_t n, float scale, Bf16* out);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_SOFTMAX_H_
