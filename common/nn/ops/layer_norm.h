// Row-wise LayerNorm (torch nn.LayerNorm over the last dim, biased variance, eps inside the
// square root): y = (x - mean) / sqrt(var + eps) * gamma + beta. Spec §2.1 (eps = 1e-5).
// x, y: (rows, dim) row-major (y may equal x); gamma, beta: dim values. Mean and variance are
// accumulated in double. Stateless and thread-safe.
// The row kernel is compiled once per SIMD level and picked at run time (common/base/simd.h,
// LODGE_MAX_SIMD); every level gives the same bits (layer_norm_lanes.inc).
#ifndef LODGE_COMMON_NN_OPS_LAYER_NORM_H_
#define LODGE_COMMON_NN_OPS_LAYER_NORM_H_

#include <cstdint>

#include "common/base/simd.h"

namespace lodge::nn::ops {

inline constexpr float kLayerNormEps = 1e-5f;  // torch nn.LayerNorm default, spec §2.1

// Rows are `x_stride` / `y_stride` floats apart.
void LayerNormRows(const float* x, int64_t x_stride, int64_t rows, int64_t dim, const float* gamma,
                   const float* beta, float* y, int64_t y_stride, float eps = kLayerNormEps);
// The copy compiled for `level` (tests of bit-identity); level must not exceed the CPU's.
void LayerNormRowsAtLevel(SimdLevel level, const float* x, int64_t x_stride, int64_t rows,
                          int64_t dim, const float* gamma, const float* beta, float* y,
                          int64_t y_stride, float eps = kLayerNormEps);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_LAYER_NORM_H_
