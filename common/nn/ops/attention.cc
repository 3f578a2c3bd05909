#include "common/nn/ops/attention.h"

#include <cmath>

#include "common/base/check.h"

namespace lodge::nn::ops {

void SoftmaxRowsInPlace(MatrixRef x) {
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    float* row = x.row(r).data();
    const Eigen::Index n = x.cols();
    float mx = row[0];
    for (Eigen::Index i = 1; i < n; ++i) mx = row[i] > mx ? row[i] : mx;
    float sum = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      row[i] = std::exp(row[i] - mx);
      sum += row[i];
    }
    const float inv = 1.0f / sum;
    for (Eigen::Index i = 0; i < n; ++i) row[i] *= inv;
  }
}

void MultiHeadAttention(MatrixRef q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
                        const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
                        MatrixRef scores, MatrixRef out, GemmWorkspace& ws) {
  const Eigen::Index d = q.cols();
  const Eigen::Index l1 = k1.rows();
  const Eigen::Index l2 = k2.rows();
  LODGE_CHECK(num_heads > 0 && d % num_heads == 0, "D=%ld heads=%d", static_cast<long>(d),
              num_heads);
  LODGE_CHECK(k1.cols() == d && v1.cols() == d && v1.rows() == l1 && v2.rows() == l2 &&
                  (l2 == 0 || (k2.cols() == d && v2.cols() == d)),
              "attention K/V shapes");
  LODGE_CHECK(scores.rows() == q.rows() && scores.cols() == l1 + l2, "attention scores shape");
  LODGE_CHECK(out.rows() == q.rows() && out.cols() == d, "attention output shape");
  const Eigen::Index dh = d / num_heads;
  // torch: q = q / math.sqrt(E) before bmm(q, k^T).
  q *= static_cast<float>(1.0 / std::sqrt(static_cast<double>(dh)));
  for (int h = 0; h < num_heads; ++h) {
    const Eigen::Index c = h * dh;
    const float* qh = q.data() + c;
    float* s = scores.data();
    const Eigen::Index lq = q.rows();
    const Eigen::Index lds = scores.outerStride();
    GemmABt(qh, q.outerStride(), k1.data() + c, k1.outerStride(), s, lds, lq, l1, dh, false, ws);
    if (l2 > 0) {
      GemmABt(qh, q.outerStride(), k2.data() + c, k2.outerStride(), s + l1, lds, lq, l2, dh,
              false, ws);
    }
    SoftmaxRowsInPlace(scores);
    float* oh = out.data() + c;
    GemmAB(s, lds, v1.data() + c, v1.outerStride(), oh, out.outerStride(), lq, dh, l1, false, ws);
    if (l2 > 0) {
      GemmAB(s + l1, lds, v2.data() + c, v2.outerStride(), oh, out.outerStride(), lq, dh, l2,
             true, ws);
    }
  }
}

}  // namespace lodge::nn::ops
