#include "common/features/spectral.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "common/base/check.h"

namespace lodge::features {

void PowerToDb(MatrixRM* s, const PowerToDbOptions& options) {
  PowerToDb(Eigen::Ref<MatrixRM>(*s), options);
}

void PowerToDb(Eigen::Ref<MatrixRM> s_ref, const PowerToDbOptions& options) {
  Eigen::Ref<MatrixRM>* s = &s_ref;
  LODGE_CHECK(s_ref.rows() <= 1 || s_ref.outerStride() == s_ref.cols(),
              "PowerToDb needs a contiguous matrix");
  // numpy value-based casting: the python-float constants become float32 against a float32 array.
  const float amin = static_cast<float>(options.amin);
  const float ref_db = static_cast<float>(
      10.0 *
      static_cast<float>(std::log10(std::max(static_cast<double>(amin), std::fabs(options.ref)))));
  float* d = s->data();
  const Eigen::Index n = s->size();
  float max_db = -INFINITY;
  for (Eigen::Index i = 0; i < n; ++i) {
    const float log10f_v =
        static_cast<float>(std::log10(static_cast<double>(std::max(amin, d[i]))));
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

MatrixRM Mfcc(const Eigen::Ref<const MatrixRM>& db, int n_mfcc) {
  const int n = static_cast<int>(db.cols());
  const int k_out = std::min(n_mfcc, n);
  // DCT-II ortho basis, transposed: basis_t[j][k] (k_out padded to whole vectors with zeros).
  typedef double V8d __attribute__((vector_size(64)));
  const int n_vec = (k_out + 7) / 8;
  std::vector<V8d> basis_t(static_cast<size_t>(n) * n_vec);
  for (int j = 0; j < n; ++j) {
    for (int k = 0; k < n_vec * 8; ++k) {
      const double s = std::sqrt((k == 0 ? 1.0 : 2.0) / n);
      basis_t[j * n_vec + k / 8][k % 8] =
          k < k_out ? s * std::cos(std::numbers::pi * k * (2 * j + 1) / (2.0 * n)) : 0.0;
    }
  }
  MatrixRM out(db.rows(), k_out);
  std::vector<V8d> acc(static_cast<size_t>(n_vec));
  for (Eigen::Index t = 0; t < db.rows(); ++t) {
    const float* row = db.row(t).data();
    for (int v = 0; v < n_vec; ++v) acc[v] = V8d{};
    for (int j = 0; j < n; ++j) {
      const double x = row[j];
      for (int v = 0; v < n_vec; ++v) acc[v] += x * basis_t[j * n_vec + v];
    }
    for (int k = 0; k < k_out; ++k) out(t, k) = static_cast<float>(acc[k / 8][k % 8]);
  }
  return out;
}

}  // namespace lodge::features
