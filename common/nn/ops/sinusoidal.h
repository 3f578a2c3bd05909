// The sinusoidal timestep embedding of the official code (EDGE `SinusoidalPosEmb`, spec §2.1):
//   half = dim / 2, f_j = exp(-j ln(10000) / (half - 1)), j = 0..half-1,
//   emb = [sin(t f_0) .. sin(t f_{half-1}), cos(t f_0) .. cos(t f_{half-1})]   (sin first).
// Evaluated as torch does in float32: f_j = expf(j * (float)(-ln(10000)/(half-1))), the angle
// (float)t * f_j rounded to float, then sin/cos of that float. out: dim values.
#ifndef LODGE_COMMON_NN_OPS_SINUSOIDAL_H_
#define LODGE_COMMON_NN_OPS_SINUSOIDAL_H_

namespace lodge::nn::ops {

void SinusoidalTimestepEmbedding(int t, int dim, float* out);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_SINUSOIDAL_H_
