#include "common/nn/layers/rotary.h"

#include <cmath>

#include "common/base/check.h"
#include "common/base/simd.h"

namespace lodge::nn {

RotaryTable::RotaryTable(const float* freqs, int dim, int max_positions)
    : dim_(dim), max_positions_(max_positions) {
  LODGE_CHECK(dim > 0 && dim % 2 == 0 && max_positions > 0, "rotary dim %d positions %d", dim,
              max_positions);
  const int half = dim / 2;
  cos_.resize(static_cast<size_t>(max_positions) * half);
  sin_.resize(cos_.size());
  for (int p = 0; p < max_positions; ++p) {
    for (int i = 0; i < half; ++i) {
      const float angle = static_cast<float>(p) * freqs[i];  // float32, as torch's einsum
      cos_[static_cast<size_t>(p) * half + i] = static_cast<float>(std::cos(double{angle}));
      sin_[static_cast<size_t>(p) * half + i] = static_cast<float>(std::sin(double{angle}));
    }
  }
}

namespace {

// out row r = rotate(x row r) with the table rows c, s of its position (rotary.h), compiled once
// per SIMD level (common/base/simd.h): element-wise products and sums only, -ffp-contract=off
// (the file's property), so every level gives the same bits.
#define LODGE_ROTARY_KERNEL                                                                \
  void Rotate(const float* x, int64_t x_stride, int rows, int half, const float* cos_rows, \
              const float* sin_rows, float* out, int64_t out_stride) {                     \
    for (int r = 0; r < rows; ++r) {                                                       \
      const float* xr = x + r * x_stride;                                                  \
      float* yr = out + r * out_stride;                                                    \
      const float* c = cos_rows + static_cast<size_t>(r) * half;                           \
      const float* s = sin_rows + static_cast<size_t>(r) * half;                           \
      for (int i = 0; i < half; ++i) {                                                     \
        const float a = xr[2 * i];                                                         \
        const float b = xr[2 * i + 1];                                                     \
        yr[2 * i] = a * c[i] - b * s[i];                                                   \
        yr[2 * i + 1] = b * c[i] + a * s[i];                                               \
      }                                                                                    \
    }                                                                                      \
  }

namespace baseline {
LODGE_ROTARY_KERNEL
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
LODGE_ROTARY_KERNEL
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
LODGE_ROTARY_KERNEL
}  // namespace avx512
LODGE_SIMD_END
#undef LODGE_ROTARY_KERNEL

using RotateFn = void (*)(const float*, int64_t, int, int, const float*, const float*, float*,
                          int64_t);

RotateFn RotateAt(SimdLevel level) {
  return PickForLevel<RotateFn>(level, avx512::Rotate, avx2::Rotate, baseline::Rotate);
}

}  // namespace

void RotaryTable::Apply(const float* x, int64_t x_stride, int rows, int first_position, float* out,
                        int64_t out_stride) const {
  static const RotateFn fn = RotateAt(ActiveSimdLevel());
  ApplyWith(fn, x, x_stride, rows, first_position, out, out_stride);
}

void RotaryTable::ApplyAtLevel(SimdLevel level, const float* x, int64_t x_stride, int rows,
                               int first_position, float* out, int64_t out_stride) const {
  LODGE_CHECK(level <= ActiveSimdLevel(), "rotary: SIMD level %s above this CPU's %s",
              SimdLevelName(level), SimdLevelName(ActiveSimdLevel()));
  ApplyWith(RotateAt(level), x, x_stride, rows, first_position, out, out_stride);
}

void RotaryTable::ApplyWith(RotateFn fn, const float* x, int64_t x_stride, int rows,
                            int first_position, float* out, int64_t out_stride) const {
  LODGE_CHECK(first_position >= 0 && first_position + rows <= max_positions_,
              "rotary positions [%d, %d) beyond table of %d", first_position, first_position + rows,
              max_positions_);
  const int half = dim_ / 2;
  const size_t first = static_cast<size_t>(first_position) * half;
  fn(x, x_stride, rows, half, cos_.data() + first, sin_.data() + first, out, out_stride);
}

}  // namespace lodge::nn
