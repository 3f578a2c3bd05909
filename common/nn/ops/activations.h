// Element-wise activations of the LODGE networks, in place on float32 arrays (spec §2.1):
//   Gelu  exact GELU, 0.5 x (1 + erf(x / sqrt 2))         (torch F.gelu, approximate='none')
//   Mish  x tanh(log1p(exp x))                            (torch nn.Mish)
//   Silu  x / (1 + exp(-x))                                (torch nn.SiLU)
// Evaluated per element in float with the C library's erf/tanh/log1p/exp, like torch's scalar
// CPU kernels. Stateless and thread-safe.
#ifndef LODGE_COMMON_NN_OPS_ACTIVATIONS_H_
#define LODGE_COMMON_NN_OPS_ACTIVATIONS_H_

#include <cstdint>

namespace lodge::nn::ops {

void GeluInPlace(float* x, int64_t n);
void MishInPlace(float* x, int64_t n);
void SiluInPlace(float* x, int64_t n);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_ACTIVATIONS_H_
