#include "common/nn/ops/attention.h"

#include <cmath>

#include "common/base/check.h"
#include "common/nn/ops/intra_op_pool.h"

namespace lodge::nn::ops {

void SoftmaxRowsInPlace(MatrixRef x) {
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    Eigen::Map<Eigen::ArrayXf> row(x.row(r).data(), x.cols());
    const float mx = row.maxCoeff();
    row = (row - mx).exp();  // Eigen's vectorized expf (~1 ulp, as torch's SLEEF expf)
    row *= 1.0f / row.sum();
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
  const Eigen::Index lq = q.rows();
  LODGE_CHECK(scores.rows() >= ws.threads() * lq && scores.cols() == l1 + l2,
              "attention scores shape");
  LODGE_CHECK(out.rows() == q.rows() && out.cols() == d, "attention output shape");
  const Eigen::Index dh = d / num_heads;
  // torch: q = q / math.sqrt(E) before bmm(q, k^T).
  q *= static_cast<float>(1.0 / std::sqrt(static_cast<double>(dh)));
  ws.pool().Run(num_heads, [&](int h, int slot) {
    const Eigen::Index c = h * dh;
    const float* qh = q.data() + c;
    const Eigen::Index lds = scores.outerStride();
    float* s = scores.data() + slot * lq * lds;
    const Eigen::Index ldq = q.outerStride();
    GemmABtInSlot(qh, ldq, k1.data() + c, k1.outerStride(), s, lds, lq, l1, dh, false, ws, slot);
    if (l2 > 0) {
      GemmABtInSlot(qh, ldq, k2.data() + c, k2.outerStride(), s + l1, lds, lq, l2, dh, false, ws,
                    slot);
    }
    SoftmaxRowsInPlace(scores.middleRows(slot * lq, lq));
    float* oh = out.data() + c;
    const Eigen::Index ldo = out.outerStride();
    GemmABInSlot(s, lds, v1.data() + c, v1.outerStride(), oh, ldo, lq, dh, l1, false, ws, slot);
    if (l2 > 0) {
      GemmABInSlot(s + l1, lds, v2.data() + c, v2.outerStride(), oh, ldo, lq, dh, l2, true, ws,
                   slot);
    }
  });
}

}  // namespace lodge::nn::ops
