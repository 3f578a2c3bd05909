#include "common/nn/layers/rotary.h"

#include <cmath>

#include "common/base/check.h"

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

void RotaryTable::Apply(const float* x, int64_t x_stride, int rows, int first_position, float* out,
                        int64_t out_stride) const {
  LODGE_CHECK(first_position >= 0 && first_position + rows <= max_positions_,
              "rotary positions [%d, %d) beyond table of %d", first_position, first_position + rows,
              max_positions_);
  const int half = dim_ / 2;
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + r * x_stride;
    float* yr = out + r * out_stride;
    const float* c = cos_.data() + static_cast<size_t>(first_position + r) * half;
    const float* s = sin_.data() + static_cast<size_t>(first_position + r) * half;
    for (int i = 0; i < half; ++i) {
      const float a = xr[2 * i];
      const float b = xr[2 * i + 1];
      yr[2 * i] = a * c[i] - b * s[i];
      yr[2 * i + 1] = b * c[i] + a * s[i];
    }
  }
}

}  // namespace lodge::nn
