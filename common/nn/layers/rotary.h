// Rotary position embedding as used by LODGE (rotary_embedding_torch, spec §2.1): applied to the
// whole D-dim token (shared by all heads) with interleaved pairs,
//   (x_{2i}, x_{2i+1}) -> (x_{2i} cos θ - x_{2i+1} sin θ, x_{2i+1} cos θ + x_{2i} sin θ),
//   θ_{p,i} = p * freqs_i (float32 product), freqs = the checkpoint buffer `rotary.freqs` (D/2,)
//   = 10000^(-2i/D). Positions start at 0 for every sequence (queries and memory separately).
// Immutable table of cos/sin for positions 0..max_positions-1: (max_positions, D/2) each.
// Thread-safe after construction. The row kernel is compiled once per SIMD level and picked at
// run time (common/base/simd.h); every level gives the same bits.
#ifndef LODGE_COMMON_NN_LAYERS_ROTARY_H_
#define LODGE_COMMON_NN_LAYERS_ROTARY_H_

#include <vector>

#include "common/base/simd.h"
#include "common/base/tensor.h"

namespace lodge::nn {

class RotaryTable {
 public:
  RotaryTable() = default;
  // freqs: dim/2 values.
  RotaryTable(const float* freqs, int dim, int max_positions);

  int dim() const { return dim_; }
  int max_positions() const { return max_positions_; }

  // out row r = rotate(x row r, position first_position + r). x, out: (rows, dim) row-major
  // with row strides x_stride / out_stride; out must not alias x.
  void Apply(const float* x, int64_t x_stride, int rows, int first_position, float* out,
             int64_t out_stride) const;
  // The same with the copy compiled for `level` (tests of bit-identity; level <= the CPU's).
  void ApplyAtLevel(SimdLevel level, const float* x, int64_t x_stride, int rows, int first_position,
                    float* out, int64_t out_stride) const;

 private:
  using RotateFn = void (*)(const float*, int64_t, int, int, const float*, const float*, float*,
                            int64_t);
  void ApplyWith(RotateFn fn, const float* x, int64_t x_stride, int rows, int first_position,
                 float* out, int64_t out_stride) const;

  int dim_ = 0;
  int max_positions_ = 0;
  std::vector<float> cos_;  // (max_positions, dim/2)
  std::vector<float> sin_;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_ROTARY_H_
