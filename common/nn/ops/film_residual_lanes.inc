// The kernel of film_residual.cc, compiled once per SIMD level (common/base/simd.h): included
// inside a namespace per level; GCC vectorizes the inner loop at the level's width and
// -ffp-contract=off keeps the three operations separate, so every level gives the same bits.
// NOLINT(build/header_guard): included several times on purpose.

void FilmResidualRows(float* h, int64_t h_stride, const float* y, int64_t y_stride,
                      const float* scale, const float* shift, int64_t rows, int64_t dim) {
  for (int64_t r = 0; r < rows; ++r) {
    float* __restrict hr = h + r * h_stride;
    const float* __restrict yr = y + r * y_stride;
    for (int64_t i = 0; i < dim; ++i) hr[i] += (scale[i] + 1.0f) * yr[i] + shift[i];
  }
}
