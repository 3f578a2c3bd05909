#include "common/nn/ops/sinusoidal.h"

#include <cmath>

#include "common/base/check.h"

namespace lodge::nn::ops {

void SinusoidalTimestepEmbedding(int t, int dim, float* out) {
  LODGE_CHECK(dim >= 4 && dim % 2 == 0, "timestep embedding dim %d", dim);
  const int half = dim / 2;
  constexpr double kMaxPeriodLog = 9.210340371976184;  // ln(10000), EDGE SinusoidalPosEmb
  const float step = static_cast<float>(-kMaxPeriodLog / (half - 1));
  const float tf = static_cast<float>(t);
  for (int j = 0; j < half; ++j) {
    const float freq = std::exp(static_cast<float>(j) * step);
    const float angle = tf * freq;
    out[j] = static_cast<float>(std::sin(static_cast<double>(angle)));
    out[half + j] = static_cast<float>(std::cos(static_cast<double>(angle)));
  }
}

}  // namespace lodge::nn::ops
