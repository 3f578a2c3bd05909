// The sinusoidal timestep embedding of the official code (EDGE `SinusoidalPosEmb`, spec §2.1):
//   half = dim / 2, f_j = exp(-j ln(10000) / (half - 1)), j = 0..half-1,
//   emb = [sin(t f_0) .. sin(t f_{half-1}), cos(t f_0) .. cos(t f_{half-1})]   (sin first).
// Evaluated as torch does in float32: the argument j * (float)(-ln(10000)/(half-1)) rounded to
// float, f_j = expf of it, the angle (float)t * f_j rounded to float, then sinf/cosf of it.
// out: dim values.
//
// Which expf/sinf/cosf: the three are elementwise torch ops, and torch's CPU kernels evaluate
// them with SLEEF's 1-ulp functions (Sleef_*f8_u10 / *f16_u10, FMA) on AVX2/AVX-512 machines and
// with libm on machines without AVX2 (its DEFAULT kernel). The two differ by 1 ulp for some
// arguments, and t = 999 turns 1 ulp of f_j into ~4e-5 of the angle, so we call the same
// functions: SLEEF's scalar FMA build (Sleef_*f1_u10purecfma, the same algorithm and operation
// order as the vector ones; libsleef-dev) where the CPU has AVX2 + FMA, libm otherwise.
// Checked against the official golden time embedding (tests/nn).
#ifndef LODGE_COMMON_NN_OPS_SINUSOIDAL_H_
#define LODGE_COMMON_NN_OPS_SINUSOIDAL_H_

namespace lodge::nn::ops {

enum class TimestepMath {
  kSleefFma,  // SLEEF u10 with FMA: torch on AVX2 / AVX-512 CPUs
  kLibm,      // glibc expf/sinf/cosf: torch's DEFAULT (non-vector) kernels
};

// What torch would use on this CPU.
TimestepMath DetectTimestepMath();

void SinusoidalTimestepEmbedding(int t, int dim, TimestepMath math, float* out);

// With DetectTimestepMath().
inline void SinusoidalTimestepEmbedding(int t, int dim, float* out) {
  SinusoidalTimestepEmbedding(t, dim, DetectTimestepMath(), out);
}

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_SINUSOIDAL_H_
