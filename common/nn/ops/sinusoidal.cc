#include "common/nn/ops/sinusoidal.h"

// sleef.h declares its FMA variants (Sleef_*_u10purecfma) only where the compiler targets FMA
// (FP_FAST_FMA, from -mavx2). The portable build (-march=x86-64-v2) calls them only after
// DetectTimestepMath() found AVX2 + FMA at run time, so they are declared regardless.
#ifndef FP_FAST_FMA
#define FP_FAST_FMA
#define LODGE_SLEEF_FMA_DECLARED_HERE
#endif
#include <sleef.h>
#ifdef LODGE_SLEEF_FMA_DECLARED_HERE
#undef FP_FAST_FMA
#undef LODGE_SLEEF_FMA_DECLARED_HERE
#endif

#include <cmath>

#include "common/base/check.h"

namespace lodge::nn::ops {

TimestepMath DetectTimestepMath() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? TimestepMath::kSleefFma
                                                                         : TimestepMath::kLibm;
}

void SinusoidalTimestepEmbedding(int t, int dim, TimestepMath math, float* out) {
  LODGE_CHECK(dim >= 4 && dim % 2 == 0, "timestep embedding dim %d", dim);
  const int half = dim / 2;
  constexpr double kMaxPeriodLog = 9.210340371976184;  // ln(10000), EDGE SinusoidalPosEmb
  const float step = static_cast<float>(-kMaxPeriodLog / (half - 1));
  const float tf = static_cast<float>(t);
  for (int j = 0; j < half; ++j) {
    const float arg = static_cast<float>(j) * step;
    if (math == TimestepMath::kSleefFma) {
      const float angle = tf * Sleef_expf1_u10purecfma(arg);
      out[j] = Sleef_sinf1_u10purecfma(angle);
      out[half + j] = Sleef_cosf1_u10purecfma(angle);
    } else {
      const float angle = tf * std::exp(arg);
      out[j] = std::sin(angle);
      out[half + j] = std::cos(angle);
    }
  }
}

}  // namespace lodge::nn::ops
