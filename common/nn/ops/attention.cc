#include "common/nn/ops/attention.h"

#include <algorithm>
#include <cmath>

#include "common/base/check.h"
#include "common/nn/ops/intra_op_pool.h"
#include "common/nn/ops/softmax.h"

namespace lodge::nn::ops {

namespace {

// Rows per pool task of the bf16 roundings.
constexpr int64_t kConvertRows = 32;

// One block of rows to round to bf16: rows of x (stride ldx) times scale into out (row length
// cols).
struct RoundJob {
  const float* x;
  int64_t ldx, rows, cols;
  float scale;
  Bf16* out;
};

// Every job's rows rounded, in blocks of kConvertRows, in one pass over the pool.
template <size_t N>
void RoundRows(const RoundJob (&jobs)[N], GemmWorkspace& ws) {
  int64_t first[N + 1] = {0};
  for (size_t i = 0; i < N; ++i)
    first[i + 1] = first[i] + (jobs[i].rows + kConvertRows - 1) / kConvertRows;
  ws.pool().Run(static_cast<int>(first[N]), [&](int task, int) {
    size_t i = 0;
    while (task >= first[i + 1]) ++i;
    const RoundJob& j = jobs[i];
    const int64_t r0 = (task - first[i]) * kConvertRows;
    const int64_t r1 = std::min(j.rows, r0 + kConvertRows);
    for (int64_t r = r0; r < r1; ++r) {
      if (j.scale == 1.0f) {
        ConvertToBf16(j.x + r * j.ldx, j.cols, j.out + r * j.cols);
      } else {
        ConvertScaledToBf16(j.x + r * j.ldx, j.cols, j.scale, j.out + r * j.cols);
      }
    }
  });
}

// The bf16 path of MultiHeadAttention (attention.h): q is scaled while it is rounded.
void Bf16Heads(const MatrixRef& q, float q_scale, const ConstMatrixRef& k1,
               const ConstMatrixRef& v1, const ConstMatrixRef& k2, const ConstMatrixRef& v2,
               int num_heads, MatrixRef& scores, MatrixRef& out, GemmWorkspace& ws,
               const AttentionBf16Buffers& b) {
  const int64_t d = q.cols(), lq = q.rows(), l1 = k1.rows(), l2 = k2.rows(), lm = l1 + l2;
  const int64_t dh = d / num_heads;
  // Q (scaled while it is rounded), K and V blocks: one pass over the pool (l2 may be 0).
  const RoundJob jobs[] = {{q.data(), q.outerStride(), lq, d, q_scale, b.q},
                           {k1.data(), k1.outerStride(), l1, d, 1.0f, b.k},
                           {v1.data(), v1.outerStride(), l1, d, 1.0f, b.v},
                           {k2.data(), k2.outerStride(), l2, d, 1.0f, b.k + l1 * d},
                           {v2.data(), v2.outerStride(), l2, d, 1.0f, b.v + l1 * d}};
  RoundRows(jobs, ws);
  const int64_t ldp = SoftmaxPaddedCols(lm);
  const int64_t lds = scores.outerStride();
  const RowPadding padding = lds >= ldp ? RowPadding::kScratch : RowPadding::kNone;
  const int64_t ldo = out.outerStride();
  ws.pool().Run(num_heads, [&](int h, int slot) {
    const int64_t c = h * dh;
    float* s = scores.data() + slot * lq * lds;
    Bf16* p = b.p + slot * lq * ldp;
    float* inv = b.inv_sum + slot * lq;
    GemmABtInSlot(b.q + c, d, b.k + c, d, s, lds, lq, lm, dh, ws, slot);
    ExpRowsToBf16(s, lds, lq, lm, p, ldp, inv, padding);  // unnormalised P, 1 / row sums
    float* o = out.data() + c;
    GemmABInSlot(p, ldp, b.v + c, d, o, ldo, lq, dh, lm, ws, slot);
    for (int64_t r = 0; r < lq; ++r) {
      for (int64_t j = 0; j < dh; ++j) o[r * ldo + j] *= inv[r];
    }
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
