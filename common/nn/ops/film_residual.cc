#include "common/nn/ops/film_residual.h"

#include "common/base/check.h"

namespace lodge::nn::ops {
namespace {

namespace baseline {
#include "common/nn/ops/film_residual_lanes.inc"
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
#include "common/nn/ops/film_residual_lanes.inc"
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
#include "common/nn/ops/film_residual_lanes.inc"
}  // namespace avx512
LODGE_SIMD_END

using RowsFn = void (*)(float*, int64_t, const float*, int64_t, const float*, const float*, int64_t,
                        int64_t);

RowsFn At(SimdLevel level) {
  return PickForLevel<RowsFn>(level, avx512::FilmResidualRows, avx2::FilmResidualRows,
                              baseline::FilmResidualRows);
}

}  // namespace

void FilmResidualRows(float* h, int64_t h_stride, const float* y, int64_t y_stride,
                      const float* scale, const float* shift, int64_t rows, int64_t dim) {
  static const RowsFn fn = At(ActiveSimdLevel());
  fn(h, h_stride, y, y_stride, scale, shift, rows, dim);
}

void FilmResidualRowsAtLevel(SimdLevel level, float* h, int64_t h_stride, const float* y,
                             int64_t y_stride, const float* scale, const float* shift, int64_t rows,
                             int64_t dim) {
  LODGE_CHECK(level <= ActiveSimdLevel(), "FiLM residual: SIMD level %s above this CPU's %s",
              SimdLevelName(level), SimdLevelName(ActiveSimdLevel()));
  At(level)(h, h_stride, y, y_stride, scale, shift, rows, dim);
}

}  // namespace lodge::nn::ops
