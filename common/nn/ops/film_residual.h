// The FiLM residual of a decoder sublayer (spec §2.1, FiLMTransformerDecoderLayer):
//   h = h + ((1 + scale) * y + shift)      element-wise, per row
// h: (rows, dim) updated in place, rows h_stride floats apart; y: (rows, dim), y_stride apart;
// scale, shift: dim values (one FiLM block's [scale | shift]); y must not overlap h. Operation
// order as written:
// (scale + 1), times y, plus shift, then added to h.
//
// Compiled once per SIMD level and picked at run time (common/base/simd.h, LODGE_MAX_SIMD):
// element-wise IEEE operations only, compiled with -ffp-contract=off, so every level gives
// the same bits. Stateless and thread-safe.
#ifndef LODGE_COMMON_NN_OPS_FILM_RESIDUAL_H_
#define LODGE_COMMON_NN_OPS_FILM_RESIDUAL_H_

#include <cstdint>

#include "common/base/simd.h"

namespace lodge::nn::ops {

void FilmResidualRows(float* h, int64_t h_stride, const float* y, int64_t y_stride,
                      const float* scale, const float* shift, int64_t rows, int64_t dim);
// The copy compiled for `level` (tests of bit-identity); level must not exceed the CPU's.
void FilmResidualRowsAtLevel(SimdLevel level, float* h, int64_t h_stride, const float* y,
                             int64_t y_stride, const float* scale, const float* shift, int64_t rows,
                             int64_t dim);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_FILM_RESIDUAL_H_
