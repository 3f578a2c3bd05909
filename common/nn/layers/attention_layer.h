// Multi-head attention sublayer of LODGE (torch nn.MultiheadAttention, batch_first, no masks,
// dropout inactive; spec §2.1) with rotary applied to the whole token before the projections:
//   SA(y) = out_proj(MHA(q = k = rot(y), v = y))
// Checkpoint tensors (relative to the module): in_proj_weight (3D, D) rows [Wq; Wk; Wv],
// in_proj_bias (3D), out_proj.{weight (D, D), bias (D)}.
// LayerBuffers: the work buffers one transformer layer needs on `rows` tokens, sized once per
// request and shared by every layer (not thread-safe; one per scratch). Weights are immutable
// views into the bundle.
#ifndef LODGE_COMMON_NN_LAYERS_ATTENTION_LAYER_H_
#define LODGE_COMMON_NN_LAYERS_ATTENTION_LAYER_H_

#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/layers/linear.h"
#include "common/nn/layers/rotary.h"
#include "common/nn/ops/attention.h"

namespace lodge::nn {

struct AttentionWeights {
  Linear in_proj;   // (3D, D)
  Linear out_proj;  // (D, D)
  static StatusOr<AttentionWeights> Load(const bundle::Bundle& bundle, const std::string& name,
                                         int dim);
  Linear qk() const { return in_proj.Rows(0, 2 * out_proj.out); }
  Linear q() const { return in_proj.Rows(0, out_proj.out); }
  Linear k() const { return in_proj.Rows(out_proj.out, out_proj.out); }
  Linear v() const { return in_proj.Rows(2 * out_proj.out, out_proj.out); }
};

// Work buffers for one layer application on `rows` tokens (sized once, reused for every layer).
struct LayerBuffers {
  MatrixRM xn;              // (rows, D) LayerNorm output
  MatrixRM rot;             // (rows, D) rotated
  MatrixRM qk;              // (rows, 2D) self-attention Q|K
  MatrixRM q;               // (rows, D) cross-attention Q
  MatrixRM v;               // (rows, D)
  MatrixRM attn;            // (rows, D) attention heads before out_proj
  MatrixRM sub;             // (rows, D) sublayer output
  MatrixRM ff;              // (rows, FF)
  MatrixRM tail_k, tail_v;  // (memory tail rows, D)
  // bf16 activations, used when the layer's weights are bf16 (the projections write them,
  // ops/gemm.h DenseBf16; ops/attention.h MultiHeadAttentionBf16 reads them): self-attention
  // Q|K (rows, 2D) and V (rows, D), cross-attention Q (rows, D), the heads' output (rows, D),
  // the feed-forward hidden (rows, FF).
  std::vector<ops::Bf16> qk_bf16, v_bf16, q_bf16, attn_bf16, ff_bf16;
  // Attention's work buffers per pool slot (scores (rows, SoftmaxPaddedCols(max(rows, memory
  // rows))); bf16: P the same in bf16, 1 / row sums (rows)), each allocated and first touched
  // by its slot's own thread (ops::IntraOpPool::RunOnEverySlot says why), and their views for
  // the self- and the cross-attention (score row strides SoftmaxPaddedCols(rows | memory rows)).
  struct AttentionSlotBuffers {
    std::vector<float> scores, inv_sum;
    std::vector<ops::Bf16> p;
  };
  std::vector<AttentionSlotBuffers> attention_slots;
  std::vector<ops::AttentionSlot> self_slots, cross_slots;
  ops::GemmWorkspace gemm;  // GEMM primitives + the window's threads (set before Resize)
  void Resize(int rows, int dim, int ff_size, int memory_rows, int tail_rows);
};

// One self-attention sublayer body on the pre-norm input h: xn = norm(h) (left in buf.xn),
// out = out_proj(MHA(rot(xn), rot(xn), xn)); rot(xn) is left in buf.rot (the golden
// "self_attn.query_rotated"), the result in buf.sub. In bf16 precision the LayerNorm and rotary
// of each 64-row block run in the task that then projects its rows (ops::DenseBf16Rows).
void SelfAttention(const AttentionWeights& w, const LayerNorm& norm, const RotaryTable& rotary,
                   int num_heads, const ConstMatrixRef& h, LayerBuffers& buf);

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_ATTENTION_LAYER_H_
