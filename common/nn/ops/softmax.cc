#include "common/nn/ops/softmax.h"

#include <cmath>
#include <cstring>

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

namespace baseline {
typedef float Vf __attribute__((vector_size(16)));
typedef int32_t Vi __attribute__((vector_size(16)));
constexpr int kWidth = 4;
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
typedef float Vf __attribute__((vector_size(32)));
typedef int32_t Vi __attribute__((vector_size(32)));
constexpr int kWidth = 8;
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
typedef float Vf __attribute__((vector_size(64)));
typedef int32_t Vi __attribute__((vector_size(64)));
constexpr int kWidth = 16;
#include "common/nn/ops/softmax_lanes.inc"
}  // namespace avx512
LODGE_SIMD_END

using RowsFn = void (*)(float*, int64_t, int64_t, int64_t);

RowsFn RowsAt(SimdLevel level) {
  switch (level) {
    case SimdLevel::kAvx512:
      return avx512::SoftmaxRows;
    case SimdLevel::kAvx2:
      return avx2::SoftmaxRows;
    case SimdLevel::kBaseline:
      break;
  }
  return baseline::SoftmaxRows;
}

}  // namespace

void SoftmaxRows(float* x, int64_t ld, int64_t rows, int64_t cols) {
  static const RowsFn fn = RowsAt(ActiveSimdLevel());
  fn(x, ld, rows, cols);
}

void SoftmaxRowsAtLevel(SimdLevel level, float* x, int64_t ld, int64_t rows, int64_t cols) {
  LODGE_CHECK(level <= ActiveSimdLevel(), "softmax: SIMD level %s above this CPU's %s",
              SimdLevelName(level), SimdLevelName(ActiveSimdLevel()));
  RowsAt(level)(x, ld, rows, cols);
}

}  // namespace lodge::nn::ops
