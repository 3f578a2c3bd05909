#include "common/nn/ops/layer_norm.h"

#include <cmath>

#include "common/base/check.h"
#include "common/base/simd.h"

namespace lodge::nn::ops {
namespace {

namespace baseline {
#include "common/nn/ops/layer_norm_lanes.inc"
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
#include "common/nn/ops/layer_norm_lanes.inc"
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
#include "common/nn/ops/layer_norm_lanes.inc"
}  // namespace avx512
LODGE_SIMD_END

using RowsFn = void (*)(const float*, int64_t, int64_t, int64_t, const float*, const float*, float*,
                        int64_t, float);

RowsFn At(SimdLevel level) {
  return PickForLevel<RowsFn>(level, avx512::LayerNormRows, avx2::LayerNormRows,
                              baseline::LayerNormRows);
}

}  // namespace

void LayerNormRows(const float* x, int64_t x_stride, int64_t rows, int64_t dim, const float* gamma,
                   const float* beta, float* y, int64_t y_stride, float eps) {
  static const RowsFn fn = At(ActiveSimdLevel());
  fn(x, x_stride, rows, dim, gamma, beta, y, y_stride, eps);
}

void LayerNormRowsAtLevel(SimdLevel level, const float* x, int64_t x_stride, int64_t rows,
                          int64_t dim, const float* gamma, const float* beta, float* y,
                          int64_t y_stride, float eps) {
  LODGE_CHECK(level <= ActiveSimdLevel(), "layer norm: SIMD level %s above this CPU's %s",
              SimdLevelName(level), SimdLevelName(ActiveSimdLevel()));
  At(level)(x, x_stride, rows, dim, gamma, beta, y, y_stride, eps);
}

}  // namespace lodge::nn::ops
