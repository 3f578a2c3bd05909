// Feature normalisation, Frechet distance and diversity of the LODGE / Bailando evaluators
// (LODGE metric/metrics_finedance.py `normalize`, `calc_fid`, `calculate_avg_distance`; spec
// features-metrics.md §3.4, §3.5).
//
// Features are (N, D) float32 row-major, one row per sequence.
//   Normalize: mu = mean(G), sigma = std(G) (population) over the ground truth G; both G and
//     the prediction P become (X - mu) / (sigma + 1e-10). float32 as numpy computes it
//     (column sums row by row in float32), so a constant GT column blows P up to the 1e10
//     scale exactly as the reference does.
//   Fid(P', G') = |mu1 - mu2|^2 + tr S1 + tr S2 - 2 tr sqrtm(S1 S2), covariances with N - 1
//     (float64, np.cov), means float32 (np.mean of float32, |mu1 - mu2|^2 rounded to float32
//     as sdot returns it). tr sqrtm(A) is computed in the eigenvalue form sum_i Re sqrt(
//     lambda_i(S1 S2)), stably: the eigenvalues of S1 S2 are those of the symmetric PSD
//     S2^1/2 S1 S2^1/2 (Eigen's SelfAdjointEigenSolver). This equals scipy's Schur sqrtm to
//     ~1e-11 relative for a well-conditioned product; where S1 or S2 is singular (fewer
//     sequences than dimensions, duplicate columns) the square roots of rounding-level
//     eigenvalues add noise of ~1e-8 relative in any method (scipy's, numpy's eigvals, ours).
//     The reference falls back to sqrtm((S1 + 1e-5 I)(S2 + 1e-5 I)) when scipy's sqrtm is not
//     finite; when that happens is reproduced by ScipySqrtmFails (fid.cc: exact zero-variance
//     columns on one side only). The traces of S1, S2 are never regularised. Real part.
//   Diversity(X) = mean over unordered pairs i < j of ||x_i - x_j|| (float32 norms summed in
//     float64), on the normalised features.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_EVAL_FID_H_
#define LODGE_COMMON_EVAL_FID_H_

#include <cstdint>
#include <vector>

#include "common/base/status.h"

namespace lodge::eval {

inline constexpr double kNormalizeEps = 1e-10;  // normalize(): std + 1e-10
inline constexpr double kFidEps = 1e-5;         // calc_fid(): offset = eye * 1e-5

// (rows, cols) float32 row-major.
struct FeatureMatrix {
  int64_t rows = 0;
  int64_t cols = 0;
  std::vector<float> data;
  const float* row(int64_t i) const { return data.data() + i * cols; }
};

// Column means and population stds of `gt`, float32 as numpy's mean/std(axis=0).
struct NormStats {
  std::vector<float> mean;
  std::vector<float> std;
};
NormStats ComputeNormStats(const FeatureMatrix& gt);
// (X - mean) / (std + 1e-10) in float32. REQUIRES: x.cols == stats.mean.size().
FeatureMatrix ApplyNorm(const FeatureMatrix& x, const NormStats& stats);

struct FidResult {
  double fid = 0;            // real part
  double mean_term = 0;      // |mu1 - mu2|^2
  double trace_sqrtm = 0;    // Re tr sqrtm(S1 S2) (regularised if `regularised`)
  bool regularised = false;  // the 1e-5 fallback was taken
};
// FID of prediction `pred` against ground truth `gt` (both already normalised). Errors: fewer
// than 2 rows in either, different column counts, non-finite input.
StatusOr<FidResult> Fid(const FeatureMatrix& pred, const FeatureMatrix& gt);

// The average pairwise distance; NaN for fewer than 2 rows (the reference divides by zero).
double Diversity(const FeatureMatrix& x);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_FID_H_
