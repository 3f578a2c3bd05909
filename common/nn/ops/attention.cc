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

// One block of rows to round to bf16: rows of x (stride ldx) into out (row length cols).
struct RoundJob {
  const float* x;
  int64_t ldx, rows, cols;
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
    for (int64_t r = r0; r < r1; ++r) ConvertToBf16(j.x + r * j.ldx, j.cols, j.out + r * j.cols);
  });
}

// The heads of bf16 attention on bf16 operands (attention.h: MultiHeadAttentionBf16), out (fp32,
// normalised in place, when out_bf16 is null) or out_bf16.
void Bf16Heads(const Bf16* q, int64_t ldq, const Bf16* k, int64_t ldk, const Bf16* v, int64_t ldv,
               int64_t lq, int64_t lm, int64_t d, int num_heads, float score_scale,
               const AttentionSlot* slots, MatrixRef& out, Bf16* out_bf16, GemmWorkspace& ws) {
  const int64_t dh = d / num_heads;
  const int64_t ldp = SoftmaxPaddedCols(lm);
  const int64_t ldo = out.outerStride();
  ws.pool().Run(num_heads, [&](int h, int slot) {
    const int64_t c = h * dh;
    const AttentionSlot& b = slots[slot];
    const RowPadding padding = b.lds >= ldp ? RowPadding::kScratch : RowPadding::kNone;
    GemmABtInSlot(q + c, ldq, k + c, ldk, b.scores, b.lds, lq, lm, dh, ws, slot);
    ExpRowsToBf16(b.scores, b.lds, lq, lm, score_scale, b.p, ldp, b.inv_sum, padding);
    float* o = out.data() + c;
    GemmABInSlot(b.p, ldp, v + c, ldv, o, ldo, lq, dh, lm, ws, slot);
    if (out_bf16 != nullptr) {
      ConvertScaledRowsToBf16(o, ldo, lq, dh, b.inv_sum, out_bf16 + c, d);
      return;
    }
    for (int64_t r = 0; r < lq; ++r) {
      for (int64_t j = 0; j < dh; ++j) o[r * ldo + j] *= b.inv_sum[r];
    }
  });
}

float QueryScale(int64_t d, int num_heads) {
  // torch: q = q / math.sqrt(E) before bmm(q, k^T).
  return static_cast<float>(1.0 / std::sqrt(static_cast<double>(d / num_heads)));
}

}  // namespace

namespace {

// MultiHeadAttention on per-slot score buffers (slots[s].scores, lds >= l1 + l2; bf16: their p
// and inv_sum too).
void Heads(MatrixRef& q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
           const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
           const AttentionSlot* slots, MatrixRef& out, GemmWorkspace& ws,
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
  for (int s = 0; s < ws.threads(); ++s) {
    LODGE_CHECK(slots[s].lds >= l1 + l2, "attention slot %d: score row stride %ld < %ld", s,
                static_cast<long>(slots[s].lds), static_cast<long>(l1 + l2));
  }
  LODGE_CHECK(out.rows() == q.rows() && out.cols() == d, "attention output shape");
  const Eigen::Index dh = d / num_heads;
  const float q_scale = QueryScale(d, num_heads);
  if (bf16 != nullptr) {
    // Q, [K1; K2] and [V1; V2] rounded to bf16 in one pass over the pool (l2 may be 0).
    const RoundJob jobs[] = {{q.data(), q.outerStride(), lq, d, bf16->q},
                             {k1.data(), k1.outerStride(), l1, d, bf16->k},
                             {v1.data(), v1.outerStride(), l1, d, bf16->v},
                             {k2.data(), k2.outerStride(), l2, d, bf16->k + l1 * d},
                             {v2.data(), v2.outerStride(), l2, d, bf16->v + l1 * d}};
    RoundRows(jobs, ws);
    Bf16Heads(bf16->q, d, bf16->k, d, bf16->v, d, lq, l1 + l2, d, num_heads, q_scale, slots, out,
              nullptr, ws);
    return;
  }
  q *= q_scale;
  ws.pool().Run(num_heads, [&](int h, int slot) {
    const Eigen::Index c = h * dh;
    const float* qh = q.data() + c;
    const Eigen::Index lds = slots[slot].lds;
    float* s = slots[slot].scores;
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

}  // namespace

void MultiHeadAttention(MatrixRef q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
                        const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
                        MatrixRef scores, MatrixRef out, GemmWorkspace& ws,
                        const AttentionBf16Buffers* bf16) {
  const int64_t lq = q.rows(), lk = k1.rows() + k2.rows();
  LODGE_CHECK(scores.rows() >= ws.threads() * lq && scores.cols() == lk, "attention scores shape");
  constexpr int kMaxSlots = 256;
  LODGE_CHECK(ws.threads() <= kMaxSlots, "attention: %d threads > %d", ws.threads(), kMaxSlots);
  AttentionSlot slots[kMaxSlots];
  const int64_t lds = scores.outerStride(), ldp = SoftmaxPaddedCols(lk);
  for (int s = 0; s < ws.threads(); ++s) {
    slots[s] = {scores.data() + s * lq * lds, lds,
                bf16 != nullptr ? bf16->p + s * lq * ldp : nullptr,
                bf16 != nullptr ? bf16->inv_sum + s * lq : nullptr};
  }
  Heads(q, k1, v1, k2, v2, num_heads, slots, out, ws, bf16);
}

void MultiHeadAttention(MatrixRef q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
                        const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
                        const AttentionSlot* slots, MatrixRef out, GemmWorkspace& ws) {
  Heads(q, k1, v1, k2, v2, num_heads, slots, out, ws, nullptr);
}

void MultiHeadAttentionBf16(const Bf16* q, int64_t ldq, const Bf16* k, int64_t ldk, const Bf16* v,
                            int64_t ldv, int64_t lq, int64_t lk, int64_t d, int num_heads,
                            const AttentionSlot* slots, MatrixRef work, Bf16* out,
                            GemmWorkspace& ws) {
  LODGE_CHECK(num_heads > 0 && d % num_heads == 0, "D=%ld heads=%d", static_cast<long>(d),
              num_heads);
  LODGE_CHECK(ldq >= d && ldk >= d && ldv >= d, "bf16 attention strides");
  for (int s = 0; s < ws.threads(); ++s) {
    LODGE_CHECK(slots[s].lds >= lk, "attention slot %d: score row stride %ld < %ld", s,
                static_cast<long>(slots[s].lds), static_cast<long>(lk));
  }
  LODGE_CHECK(work.rows() == lq && work.cols() == d, "attention work shape");
  Bf16Heads(q, ldq, k, ldk, v, ldv, lq, lk, d, num_heads, QueryScale(d, num_heads), slots, work,
            out, ws);
}

}  // namespace lodge::nn::ops
