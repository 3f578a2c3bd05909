#include "common/features/spectral.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lodge::features {

void PowerToDb(MatrixRM* s, const PowerToDbOptions& options) {
  // numpy value-based casting: the python-float constants become float32 against a float32 array.
  const float amin = static_cast<float>(options.amin);
  const float ref_db = static_cast<float>(
      10.0 * static_cast<float>(std::log10(std::max(static_cast<double>(amin), std::fabs(options.ref)))));
  float* d = s->data();
  const Eigen::Index n = s->size();
  float max_db = -INFINITY;
  for (Eigen::Index i = 0; i < n; ++i) {
    const float log10f_v = static_cast<float>(std::log10(static_cast<double>(std::max(amin, d[i]))));
    float v = 10.0f * log10f_v;
    v -= ref_db;
    d[i] = v;
    max_db = std::max(max_db, v);
  }
  if (options.top_db > 0 && n > 0) {
    const float floor_db = static_cast<float>(static_cast<double>(max_db) - options.top_db);
    for (Eigen::Index i = 0; i < n; ++i) d[i] = std::max(d[i], floor_db);
  }
}

MatrixRM Mfcc(const MatrixRM& db, int n_mfcc) {
  const int n = static_cast<int>(db.cols());
  const int k_out = std::min(n_mfcc, n);
  // DCT-II ortho basis (k_out, n), float64.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> basis(k_out, n);
  for (int k = 0; k < k_out; ++k) {
    const double s = std::sqrt((k == 0 ? 1.0 : 2.0) / n);
    for (int j = 0; j < n; ++j) basis(k, j) = s * std::cos(std::numbers::pi * k * (2 * j + 1) / (2.0 * n));
  }
  const Eigen::MatrixXd out = db.cast<double>() * basis.transpose();
  return out.cast<float>();
}

}  // namespace lodge::features
