// Scaled dot-product attention over already projected heads (the math path of torch 1.13
// nn.MultiheadAttention, no masks, dropout inactive; spec §2.1):
//   for each head h (columns h*dh .. h*dh+dh-1 of Q, K, V; dh = D / num_heads):
//     S = (Q_h / sqrt(dh)) K_h^T ; P = softmax_rows(S) (ops/softmax.h) ; O_h = P V_h
// The keys/values may come in two row blocks (K1;K2), (V1;V2) that are logically concatenated
// (the step-invariant music rows of the cross-attention memory, cached per window, and the
// per-step time/style rows); pass k2/v2 with zero rows for a single block.
// Shapes: q (Lq, D); k1, v1 (L1, D); k2, v2 (L2, D); scores (ws.threads() * Lq, L1 + L2)
// caller-owned work buffer (one (Lq, L1 + L2) block per pool slot; when its outer stride is at
// least SoftmaxPaddedCols(L1 + L2), ops/softmax.h, the columns up to there are scratch too and
// the softmax runs without its scalar tail); out (Lq, D). q is scaled in
// place by 1/sqrt(dh) (bf16: q is left as it is and scaled while it is rounded). The heads run in
// parallel on ws's pool, one head per task (each head's numbers do not depend on the thread count).
// Performs no heap allocation of its own. Thread-safe for distinct buffers.
//
// bf16 (bf16 != nullptr; the layers pass it in bf16 precision): the two products of every head
// take bf16 operands with fp32 accumulation, like the dense layers: Q, [K1; K2] and
// [V1; V2] are rounded to bf16 once per call into the caller's buffers (the key/value blocks
// concatenated, so each head is one GEMM per product), the scores stay fp32 through the softmax,
// whose normalisation is deferred (flash-attention style): O_h = (E V_h) / rowsum, E the
// exponentials exp(S - rowmax) rounded to bf16 (ops/softmax.h ExpRowsToBf16), the division a
// multiply by the fp32 1 / rowsum. The error is within the bf16 tolerance (README "Speed",
// tests/nn/nn_golden_test.cc). Shapes: q (Lq, D), k, v (L1 + L2, D),
// p (ws.threads() * Lq, SoftmaxPaddedCols(L1 + L2)), inv_sum (ws.threads() * Lq), all row-major
// with row length as leading dimension.
#ifndef LODGE_COMMON_NN_OPS_ATTENTION_H_
#define LODGE_COMMON_NN_OPS_ATTENTION_H_

#include <Eigen/Core>

#include "common/base/tensor.h"
#include "common/nn/ops/gemm.h"

namespace lodge::nn::ops {

using MatrixRef = Eigen::Ref<MatrixRM>;
using ConstMatrixRef = Eigen::Ref<const MatrixRM>;

struct AttentionBf16Buffers {
  Bf16* q;
  Bf16* k;
  Bf16* v;
  Bf16* p;
  float* inv_sum;
};

void MultiHeadAttention(MatrixRef q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
                        const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
                        MatrixRef scores, MatrixRef out, GemmWorkspace& ws,
                        const AttentionBf16Buffers* bf16 = nullptr);

// One pool slot's work buffers (the layers': each allocated by its slot's own thread,
// ops/intra_op_pool.h RunOnEverySlot): a head's scores (lq rows, stride lds >= lk; from
// SoftmaxPaddedCols(lk) on the softmax runs without its scalar tail) and, in bf16, its
// softmax's P and 1 / row sums.
struct AttentionSlot {
  float* scores;  // (lq, lk), row stride lds
  int64_t lds;
  Bf16* p;         // (lq, SoftmaxPaddedCols(lk)) dense
  float* inv_sum;  // (lq)
};

// MultiHeadAttention in fp32 on per-slot score buffers (slots: ws.threads() of them) instead
// of one scores matrix.
void MultiHeadAttention(MatrixRef q, const ConstMatrixRef& k1, const ConstMatrixRef& v1,
                        const ConstMatrixRef& k2, const ConstMatrixRef& v2, int num_heads,
                        const AttentionSlot* slots, MatrixRef out, GemmWorkspace& ws);

// The bf16 path on operands that are bf16 already (the layers in bf16 precision: their
// projections write bf16, ops/gemm.h DenseBf16): q (lq, D) with row stride ldq, k and v (lk, D)
// with strides ldk, ldv, the heads' columns as above; q unscaled (the 1 / sqrt(dh) scales the
// scores inside the softmax: the same bits as a scaled q where 1 / sqrt(dh) is a power of two,
// as for dh = 64). slots: ws.threads() work buffers, one per pool slot (a head's scores, its
// softmax's P and 1 / row sums; lds >= SoftmaxPaddedCols(lk) lets the softmax run without its
// scalar tail); work (lq, D) fp32 for the heads' unnormalised P V; out (lq, D) dense bf16:
// each output rounded once, after its normalisation.
void MultiHeadAttentionBf16(const Bf16* q, int64_t ldq, const Bf16* k, int64_t ldk, const Bf16* v,
                            int64_t ldv, int64_t lq, int64_t lk, int64_t d, int num_heads,
                            const AttentionSlot* slots, MatrixRef work, Bf16* out,
                            GemmWorkspace& ws);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_ATTENTION_H_
