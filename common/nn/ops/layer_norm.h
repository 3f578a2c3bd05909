// Row-wise LayerNorm (torch nn.LayerNorm over the last dim, biased variance, eps inside the
// square root): y = (x - mean) / sqrt(var + eps) * gamma + beta. Spec §2.1 (eps = 1e-5).
// x, y: (rows, dim) row-major (y may equal x); gamma, beta: dim values. Mean and variance are
// accumulated in double. Stateless and thread-safe.
#ifndef LODGE_COMMON_NN_OPS_LAYER_NORM_H_
#define LODGE_COMMON_NN_OPS_LAYER_NORM_H_

#include <cstdint>

namespace lodge::nn::ops {

inline constexpr float kLayerNormEps = 1e-5f;  // torch nn.LayerNorm default, spec §2.1

// Rows are `x_stride` / `y_stride` floats apart.
void LayerNormRows(const float* x, int64_t x_stride, int64_t rows, int64_t dim, const float* gamma,
                   const float* beta, float* y, int64_t y_stride, float eps = kLayerNormEps);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_LAYER_NORM_H_
