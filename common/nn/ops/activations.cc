#include "common/nn/ops/activations.h"

#include <cmath>

namespace lodge::nn::ops {

void GeluInPlace(float* x, int64_t n) {
  constexpr float kInvSqrt2 = 0.70710678118654752440f;  // 1 / sqrt(2), torch M_SQRT1_2
  for (int64_t i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + std::erf(x[i] * kInvSqrt2));
}

void MishInPlace(float* x, int64_t n) {
  for (int64_t i = 0; i < n; ++i) x[i] = x[i] * std::tanh(std::log1p(std::exp(x[i])));
}

void SiluInPlace(float* x, int64_t n) {
  for (int64_t i = 0; i < n; ++i) x[i] = x[i] / (1.0f + std::exp(-x[i]));
}

}  // namespace lodge::nn::ops
