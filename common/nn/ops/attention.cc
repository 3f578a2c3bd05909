#include "common/nn/ops/attention.h"

#include <cmath>

#include "common/base/check.h"
#include "common/nn/ops/intra_op_pool.h"
#include "common/nn/ops/softmax.h"

namespace lodge::nn::ops {

namespace {

// Rows per pool task of the bf16 roundings.
constexpr int64_t kConvertRows = 32;

// Rows [0, rows) of x (stride ldx) rounded into out (row length cols), over the pool.
void RoundRows(const float* x, int64_t ldx, int64_t rows, int64_t cols, Bf16* out,
               GemmWorkspace& ws) {
  ws.pool().ForRowBlocks(rows, kConvertRows, [&](int64_t r0, int64_t r1, int) {
    for (int64_t r = r0; r < r1; ++r) ConvertToBf16(x + r * ldx, cols, out + r * cols);
  });
}

// The bf16 path of MultiHeadAttention (attention.h): q is scaled while it is rounded.
void Bf16Heads(const MatrixRef& q, float q_scale, const ConstMatrixRef& k1,
               const ConstMatrixRef& v1, const ConstMatrixRef& k2, const ConstMatrixRef& v2,
               int num_heads, MatrixRef& scores, MatrixRef& out, GemmWorkspace& ws,
               const AttentionBf16Buffers& b) {
  const int64_t d = q.cols(), lq = q.rows(), l1 = k1.rows(), l2 = k2.rows(), lm = l1 + l2;
  const int64_t dh = d / num_heads;
  const float* qx = q.data();
  const int64_t ldq = q.outerStride();
  ws.pool().ForRowBlocks(lq, kConvertRows, [&](int64_t r0, int64_t r1, int) {
    for (int64_t r = r0; r < r1; ++r) ConvertScaledToBf16(qx + r * ldq, d, q_scale, b.q + r * d);
  });
  RoundRows(k1.data(), k1.outerStride(), l1, d, b.k, ws);
  RoundRows(v1.data(), v1.outerStride(), l1, d, b.v, ws);
  if (l2 > 0) {
    RoundRows(k2.data(), k2.outerStride(), l2, d, b.k + l1 * d, ws);
    RoundRows(v2.data(), v2.outerStride(), l2, d, b.v + l1 * d, ws);
  }
  const int64_t ldp = SoftmaxPaddedCols(lm);
  const int64_t lds = scores.outerStride();
  const RowPadding padding = lds >= ldp ? RowPadding::kScratch : RowPadding::kNone;
  ws.pool().Run(num_heads, [&](int h, int slot) {
    const int64_t c = h * dh;
    float* s = scores.data() + slot * lq * lds;
    Bf16* p = b.p + slot * lq * ldp;
    GemmABtInSlot(b.q + c, d, b.k + c, d, s, lds, lq, lm, dh, ws, slot);
    SoftmaxRowsToBf16(s, lds, lq, lm, p, ldp, padding);  // P straight to bf16: one pass over s
    GemmABInSlot(p, ldp, b.v + c, d, out.data() + c, out.outerStride(), lq, dh, lm, ws, slot);
  });
}

}  // namespace

void MultiHeadAttention(MatrixRef q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
                        const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
                        MatrixRef scores, MatrixRef out, GemmWorkspace& ws,
                        const AttentionBf16Buffers* bf16) {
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
  const float q_scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(dh)));
  if (bf16 != nullptr) {
    Bf16Heads(q, q_scale, k1, v1, k2, v2, num_heads, scores, out, ws, *bf16);
    return;
  }
  q *= q_scale;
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
    SoftmaxRows(s, lds, lq, l1 + l2,
                lds >= SoftmaxPaddedCols(l1 + l2) ? RowPadding::kScratch : RowPadding::kNone);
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
