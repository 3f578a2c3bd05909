#include "common/nn/ops/softmax.h"

#include <immintrin.h>

#include <cmath>
#include <cstring>
#include <utility>

#include "common/base/check.h"

namespace lodge::nn::ops {
namespace {

constexpr int kLanes = 16;  // sum lanes of a row (softmax_lanes.inc)

// Cephes expf (softmax.h): clamp, log2(e), ln2 = kLn2Hi + kLn2Lo, polynomial coefficients.
constexpr float kExpLo = -87.0f;  // round(-87 / ln2) = -126: 2^n stays a normal float
constexpr float kLog2e = 1.44269504088896341f;
constexpr float kRoundMagic = 12582912.0f;  // 1.5 * 2^23: x + it - it rounds x to an integer
constexpr float kLn2Hi = 0.693359375f;
constexpr float kLn2Lo = -2.12194440e-4f;
constexpr float kExpCoeffs[6] = {1.9875691500e-4f, 1.3981999507e-3f, 8.3334519073e-3f,
                                 4.1665795894e-2f, 1.6666665459e-1f, 5.0000001201e-1f};

// 2^f on [-1/2, 1/2], degree 4 (ExpRowsToBf16): the interpolant at the 5 Chebyshev nodes, in
// float; max relative error 3.5e-6 (against up to 2^-8 for the bf16 rounding of its results), and
// 2^0 = 1 exactly.
constexpr float kExp2Coeffs[5] = {1.0f, 0.6931210160255432f, 0.2402234971523285f,
                                  0.055921975523233414f, 0.00966636836528778f};

// bf16 of one float (gemm.h): the upper 16 bits rounded to nearest even; a NaN stays a quiet
// NaN. Branch-free; the lane kernels' StoreBf16 computes the same integer operations.
inline Bf16 RoundBf16(float x) {
  uint32_t u;
  std::memcpy(&u, &x, sizeof(u));
  const bool nan = static_cast<int32_t>(u & 0x7fffffffu) > 0x7f800000;
  const uint32_t rounded = (u + 0x7fffu + ((u >> 16) & 1u)) >> 16;
  return static_cast<Bf16>(nan ? (u >> 16) | 0x40u : rounded);
}

// The lane helpers pass vectors by value between always_inline functions of this file; the ABI
// note of -Wpsabi about them (clang, where the copies compile at the baseline ISA) is moot.
#pragma GCC diagnostic ignored "-Wpsabi"

// The level copies use a few of their level's instructions (softmax_lanes.inc) under GCC only:
// clang ignores simd.h's GCC target pragmas (its sanitizer builds compile every copy at the
// baseline ISA), and the generic operations the instructions replace give the same bits.
#if defined(__clang__)
#define LODGE_SOFTMAX_ISA(on) 0
#else
#define LODGE_SOFTMAX_ISA(on) on
#endif

namespace baseline {
typedef float Vf __attribute__((vector_size(16)));
typedef int32_t Vi __attribute__((vector_size(16)));
constexpr int kWidth = 4;
#define LODGE_SIMD_SSE41 LODGE_SOFTMAX_ISA(1)
#define LODGE_SIMD_AVX2 0
#define LODGE_SIMD_AVX512 0
#define LODGE_SIMD_AVX512_BF16 0
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
typedef float Vf __attribute__((vector_size(32)));
typedef int32_t Vi __attribute__((vector_size(32)));
constexpr int kWidth = 8;
#define LODGE_SIMD_SSE41 0
#define LODGE_SIMD_AVX2 LODGE_SOFTMAX_ISA(1)
#define LODGE_SIMD_AVX512 0
#define LODGE_SIMD_AVX512_BF16 0
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
typedef float Vf __attribute__((vector_size(64)));
typedef int32_t Vi __attribute__((vector_size(64)));
constexpr int kWidth = 16;
#define LODGE_SIMD_SSE41 0
#define LODGE_SIMD_AVX2 0
#define LODGE_SIMD_AVX512 LODGE_SOFTMAX_ISA(1)
#define LODGE_SIMD_AVX512_BF16 0
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace avx512
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512_BF16
namespace avx512_bf16 {
typedef float Vf __attribute__((vector_size(64)));
typedef int32_t Vi __attribute__((vector_size(64)));
constexpr int kWidth = 16;
#define LODGE_SIMD_SSE41 0
#define LODGE_SIMD_AVX2 0
#define LODGE_SIMD_AVX512 LODGE_SOFTMAX_ISA(1)
#define LODGE_SIMD_AVX512_BF16 LODGE_SOFTMAX_ISA(1)
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace avx512_bf16
LODGE_SIMD_END

#undef LODGE_SOFTMAX_ISA

using RowsFn = void (*)(float*, int64_t, int64_t, int64_t, bool);
using ConvertFn = void (*)(const float*, int64_t, Bf16*);
using ConvertScaledFn = void (*)(const float*, int64_t, int64_t, int64_t, const float*, Bf16*,
                                 int64_t);
using ExpRowsFn = void (*)(float*, int64_t, int64_t, int64_t, float, Bf16*, int64_t, float*, bool);

struct Kernels {
  RowsFn rows;
  ConvertFn convert;
  ConvertScaledFn convert_scaled;
  ExpRowsFn exp_rows;
};

#define LODGE_SOFTMAX_KERNELS(ns) \
  Kernels { ns::SoftmaxRows, ns::ConvertToBf16, ns::ConvertScaledRowsToBf16, ns::ExpRowsToBf16 }

Kernels At(SimdLevel level) {
  if (level == SimdLevel::kAvx512Bf16) return LODGE_SOFTMAX_KERNELS(avx512_bf16);
  return PickForLevel<Kernels>(level, LODGE_SOFTMAX_KERNELS(avx512), LODGE_SOFTMAX_KERNELS(avx2),
                               LODGE_SOFTMAX_KERNELS(baseline));
}
#undef LODGE_SOFTMAX_KERNELS

const Kernels& Active() {
  static const Kernels k = At(ActiveSimdLevel());
  return k;
}

void CheckLevel(SimdLevel level) {
  LODGE_CHECK(level <= ActiveSimdLevel(), "softmax: SIMD level %s above this CPU's %s",
              SimdLevelName(level), SimdLevelName(ActiveSimdLevel()));
}

// Whether a row runs as whole blocks (softmax.h: RowPadding).
bool Padded(RowPadding padding, int64_t ld, int64_t cols, const Bf16* out, int64_t ldo) {
  if (padding == RowPadding::kNone) return false;
  const int64_t whole = SoftmaxPaddedCols(cols);
  LODGE_CHECK(ld >= whole && (out == nullptr || ldo >= whole),
              "softmax: padded rows of %ld columns need ld >= %ld (ld %ld, ldo %ld)",
              static_cast<long>(cols), static_cast<long>(whole), static_cast<long>(ld),
              static_cast<long>(ldo));
  return true;
}

}  // namespace

void SoftmaxRows(float* x, int64_t ld, int64_t rows, int64_t cols, RowPadding padding) {
  Active().rows(x, ld, rows, cols, Padded(padding, ld, cols, nullptr, 0));
}

void SoftmaxRowsAtLevel(SimdLevel level, float* x, int64_t ld, int64_t rows, int64_t cols,
                        RowPadding padding) {
  CheckLevel(level);
  At(level).rows(x, ld, rows, cols, Padded(padding, ld, cols, nullptr, 0));
}

void ExpRowsToBf16(float* x, int64_t ld, int64_t rows, int64_t cols, float scale, Bf16* out,
                   int64_t ldo, float* inv_sum, RowPadding padding) {
  Active().exp_rows(x, ld, rows, cols, scale, out, ldo, inv_sum,
                    Padded(padding, ld, cols, out, ldo));
}

void ExpRowsToBf16AtLevel(SimdLevel level, float* x, int64_t ld, int64_t rows, int64_t cols,
                          float scale, Bf16* out, int64_t ldo, float* inv_sum, RowPadding padding) {
  CheckLevel(level);
  At(level).exp_rows(x, ld, rows, cols, scale, out, ldo, inv_sum,
                     Padded(padding, ld, cols, out, ldo));
}

void ConvertToBf16(const float* x, int64_t n, Bf16* out) { Active().convert(x, n, out); }

void ConvertToBf16AtLevel(SimdLevel level, const float* x, int64_t n, Bf16* out) {
  CheckLevel(level);
  At(level).convert(x, n, out);
}

void ConvertScaledToBf16(const float* x, int64_t n, float scale, Bf16* out) {
  Active().convert_scaled(x, n, 1, n, &scale, out, n);
}

void ConvertScaledToBf16AtLevel(SimdLevel level, const float* x, int64_t n, float scale,
                                Bf16* out) {
  CheckLevel(level);
  At(level).convert_scaled(x, n, 1, n, &scale, out, n);
}

void ConvertScaledRowsToBf16(const float* x, int64_t ldx, int64_t rows, int64_t cols,
                             const float* scale, Bf16* out, int64_t ldo) {
  Active().convert_scaled(x, ldx, rows, cols, scale, out, ldo);
}

}  // namespace lodge::nn::ops
