#include "common/eval/fid.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "common/base/check.h"

namespace lodge::eval {
namespace {

// numpy float32 mean over axis 0 of a C-ordered array: rows added one by one in float32, then
// divided by N in float32.
std::vector<float> ColumnMeans(const FeatureMatrix& x) {
  std::vector<float> sum(x.cols, 0.0f);
  for (int64_t i = 0; i < x.rows; ++i)
    for (int64_t c = 0; c < x.cols; ++c) sum[c] += x.row(i)[c];
  for (float& s : sum) s = s / static_cast<float>(x.rows);
  return sum;
}

// np.cov(x, rowvar=False) in float64 (N - 1).
Eigen::MatrixXd Covariance(const FeatureMatrix& x) {
  Eigen::MatrixXd m(x.rows, x.cols);
  for (int64_t i = 0; i < x.rows; ++i)
    for (int64_t c = 0; c < x.cols; ++c) m(i, c) = x.row(i)[c];
  const Eigen::RowVectorXd mean = m.colwise().mean();
  m.rowwise() -= mean;
  return (m.transpose() * m) / static_cast<double>(x.rows - 1);
}

// Whether scipy's sqrtm of S1 S2 fails (returns NaN), so that the reference takes its 1e-5
// path. Its Schur recurrence divides by R_ii + R_jj and fails where both are exactly 0 while
// the numerator is not, i.e. with two or more exact zero eigenvalues of which at least one is
// coupled to the rest. Exact zeros come from columns with exactly zero variance: one that is
// zero on both sides (constant in P' and G') is an isolated zero row and column of the product
// (scipy handles those: 0 / 0 is taken as 0); one zero on one side only is coupled. Merely
// near-singular products (fewer sequences than dimensions) do not fail in scipy and are not
// regularised (refs: predB fid_k, 20 sequences x 72 dims, takes the plain path, its fid_m with
// constant GT columns the regularised one).
bool ScipySqrtmFails(const Eigen::MatrixXd& s1, const Eigen::MatrixXd& s2) {
  int one_sided = 0, two_sided = 0;
  for (Eigen::Index i = 0; i < s1.rows(); ++i) {
    const bool z1 = s1(i, i) == 0, z2 = s2(i, i) == 0;
    if (z1 && z2)
      ++two_sided;
    else if (z1 || z2)
      ++one_sided;
  }
  return one_sided >= 1 && one_sided + two_sided >= 2;
}

// tr sqrtm(A B) for symmetric PSD A, B as sum_i sqrt(lambda_i): the eigenvalues of A B are
// those of B^1/2 A B^1/2 (eig(XY) = eig(YX)), a symmetric PSD matrix whose eigenvalues the
// self-adjoint solver finds to working accuracy even when A B is badly scaled or nearly
// singular (where a non-symmetric eigen-solver without balancing loses the small ones).
// Rounding-level negative eigenvalues count as 0, as Re sqrt of a negative number is.
double TraceSqrtmOfProduct(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eb(b);
  const Eigen::VectorXd root = eb.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const Eigen::MatrixXd b_half =
      eb.eigenvectors() * root.asDiagonal() * eb.eigenvectors().transpose();
  Eigen::MatrixXd m = b_half * a * b_half;
  m = (0.5 * (m + m.transpose())).eval();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(m, Eigen::EigenvaluesOnly);
  double tr = 0;
  for (Eigen::Index i = 0; i < em.eigenvalues().size(); ++i)
    tr += std::sqrt(std::max(em.eigenvalues()(i), 0.0));
  return tr;
}

}  // namespace

NormStats ComputeNormStats(const FeatureMatrix& gt) {
  NormStats stats;
  stats.mean = ColumnMeans(gt);
  // numpy _var: x = arr - mean (float32), x * x, column sums row by row, / N, sqrt.
  std::vector<float> sq(gt.cols, 0.0f);
  for (int64_t i = 0; i < gt.rows; ++i)
    for (int64_t c = 0; c < gt.cols; ++c) {
      const float d = gt.row(i)[c] - stats.mean[c];
      sq[c] += d * d;
    }
  stats.std.resize(gt.cols);
  for (int64_t c = 0; c < gt.cols; ++c)
    stats.std[c] = std::sqrt(sq[c] / static_cast<float>(gt.rows));
  return stats;
}

FeatureMatrix ApplyNorm(const FeatureMatrix& x, const NormStats& stats) {
  LODGE_CHECK(static_cast<size_t>(x.cols) == stats.mean.size(), "ApplyNorm: column mismatch");
  FeatureMatrix out = x;
  const float eps = static_cast<float>(kNormalizeEps);  // float32 array + python float
  for (int64_t i = 0; i < x.rows; ++i)
    for (int64_t c = 0; c < x.cols; ++c)
      out.data[i * x.cols + c] = (x.row(i)[c] - stats.mean[c]) / (stats.std[c] + eps);
  return out;
}

StatusOr<FidResult> Fid(const FeatureMatrix& pred, const FeatureMatrix& gt) {
  if (pred.rows < 2 || gt.rows < 2)
    return InvalidArgumentError("FID needs at least 2 sequences on each side (got " +
                                std::to_string(pred.rows) + " predicted, " +
                                std::to_string(gt.rows) + " ground truth)");
  if (pred.cols != gt.cols)
    return InvalidArgumentError("FID: feature sizes differ (" + std::to_string(pred.cols) +
                                " predicted vs " + std::to_string(gt.cols) + " ground truth)");
  for (const FeatureMatrix* m : {&pred, &gt})
    for (float v : m->data)
      if (!std::isfinite(v)) return InvalidArgumentError("FID: non-finite feature value");
  const std::vector<float> mu1 = ColumnMeans(pred);
  const std::vector<float> mu2 = ColumnMeans(gt);
  FidResult r;
  // diff.dot(diff) of float32 vectors: BLAS sdot accumulates in double and returns a float.
  double dot = 0;
  for (int64_t c = 0; c < pred.cols; ++c) {
    const float d = mu1[c] - mu2[c];
    dot += static_cast<double>(d) * static_cast<double>(d);
  }
  r.mean_term = static_cast<float>(dot);
  const Eigen::MatrixXd s1 = Covariance(pred);
  const Eigen::MatrixXd s2 = Covariance(gt);
  r.regularised = ScipySqrtmFails(s1, s2);
  if (r.regularised) {
    const Eigen::MatrixXd off = Eigen::MatrixXd::Identity(s1.rows(), s1.cols()) * kFidEps;
    r.trace_sqrtm = TraceSqrtmOfProduct(s1 + off, s2 + off);
  } else {
    r.trace_sqrtm = TraceSqrtmOfProduct(s1, s2);
  }
  r.fid = r.mean_term + s1.trace() + s2.trace() - 2 * r.trace_sqrtm;
  return r;
}

double Diversity(const FeatureMatrix& x) {
  if (x.rows < 2) return std::numeric_limits<double>::quiet_NaN();
  double dist = 0;
  for (int64_t i = 0; i < x.rows; ++i)
    for (int64_t j = i + 1; j < x.rows; ++j) {
      double s = 0;
      for (int64_t c = 0; c < x.cols; ++c) {
        const float d = x.row(i)[c] - x.row(j)[c];
        s += static_cast<double>(d * d);
      }
      dist += static_cast<double>(std::sqrt(static_cast<float>(s)));
    }
  const double n = static_cast<double>(x.rows);
  return dist / ((n * n - n) / 2);
}

}  // namespace lodge::eval
