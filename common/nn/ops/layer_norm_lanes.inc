// The row kernel of layer_norm.cc, compiled once per SIMD level (common/base/simd.h): included
// inside a namespace per level under that level's target pragma. Lane-wise partial sums in a
// fixed combining tree and -ffp-contract=off (the file's property), so every level computes the
// same IEEE operations in the same order and gives the same bits.
// NOLINT(build/header_guard): included several times on purpose.

// Independent partial sums (double) so that the reductions vectorize; combined in a fixed tree,
// so a row's result depends only on the row.
constexpr int64_t kLanes = 8;

double Combine(const double* acc) {
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

double RowSum(const float* x, int64_t dim) {
  double acc[kLanes] = {};
  int64_t i = 0;
  for (; i + kLanes <= dim; i += kLanes) {
    for (int64_t j = 0; j < kLanes; ++j) acc[j] += static_cast<double>(x[i + j]);
  }
  double sum = Combine(acc);
  for (; i < dim; ++i) sum += x[i];
  return sum;
}

double RowSquaredDeviation(const float* x, int64_t dim, double mean) {
  double acc[kLanes] = {};
  int64_t i = 0;
  for (; i + kLanes <= dim; i += kLanes) {
    for (int64_t j = 0; j < kLanes; ++j) {
      const double d = static_cast<double>(x[i + j]) - mean;
      acc[j] += d * d;
    }
  }
  double sq = Combine(acc);
  for (; i < dim; ++i) {
    const double d = x[i] - mean;
    sq += d * d;
  }
  return sq;
}

void LayerNormRows(const float* x, int64_t x_stride, int64_t rows, int64_t dim, const float* gamma,
                   const float* beta, float* y, int64_t y_stride, float eps) {
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * x_stride;
    float* yr = y + r * y_stride;
    const double mean = RowSum(xr, dim) / static_cast<double>(dim);
    const double var = RowSquaredDeviation(xr, dim, mean) / static_cast<double>(dim);
    const float inv = static_cast<float>(1.0 / std::sqrt(var + static_cast<double>(eps)));
    const float m = static_cast<float>(mean);
    for (int64_t i = 0; i < dim; ++i) yr[i] = (xr[i] - m) * inv * gamma[i] + beta[i];
  }
}
