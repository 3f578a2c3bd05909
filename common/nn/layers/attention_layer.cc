#include "common/nn/layers/attention_layer.h"

#include <algorithm>

#include "common/base/check.h"
#include "common/nn/ops/attention.h"
#include "common/nn/ops/intra_op_pool.h"
#include "common/nn/ops/softmax.h"

namespace lodge::nn {

StatusOr<AttentionWeights> AttentionWeights::Load(const bundle::Bundle& bundle,
                                                  const std::string& name, int dim) {
  AttentionWeights w;
  w.in_proj.out = 3 * dim;
  w.in_proj.in = dim;
  LODGE_ASSIGN_OR_RETURN(w.in_proj.weight,
                         LoadTensor(bundle, name + ".in_proj_weight", {3 * dim, dim}));
  LODGE_ASSIGN_OR_RETURN(w.in_proj.bias, LoadTensor(bundle, name + ".in_proj_bias", {3 * dim}));
  LODGE_ASSIGN_OR_RETURN(w.out_proj, Linear::Load(bundle, name + ".out_proj", dim, dim));
  return w;
}

void LayerBuffers::Resize(int rows, int dim, int ff_size, int memory_rows, int tail_rows) {
  xn.resize(rows, dim);
  rot.resize(rows, dim);
  qk.resize(rows, 2 * dim);
  q.resize(rows, dim);
  v.resize(rows, dim);
  attn.resize(rows, dim);
  sub.resize(rows, dim);
  ff.resize(rows, ff_size);
  tail_k.resize(tail_rows, dim);
  tail_v.resize(tail_rows, dim);
  const size_t n = static_cast<size_t>(rows);
  const int64_t keys = std::max(rows, memory_rows);
  qk_bf16.assign(n * 2 * dim, 0);
  v_bf16.assign(n * dim, 0);
  q_bf16.assign(n * dim, 0);
  attn_bf16.assign(n * dim, 0);
  ff_bf16.assign(n * ff_size, 0);
  const int64_t self_ld = ops::SoftmaxPaddedCols(rows);
  const int64_t cross_ld = ops::SoftmaxPaddedCols(memory_rows);
  const size_t score_elems = n * static_cast<size_t>(ops::SoftmaxPaddedCols(keys));
  const size_t threads = static_cast<size_t>(gemm.threads());
  attention_slots.assign(threads, AttentionSlotBuffers{});
  gemm.pool().RunOnEverySlot([&](int slot) {
    AttentionSlotBuffers& b = attention_slots[static_cast<size_t>(slot)];
    b.scores.assign(score_elems, 0.0f);
    b.p.assign(score_elems, 0);
    b.inv_sum.assign(n, 0.0f);
  });
  self_slots.resize(threads);
  cross_slots.resize(threads);
  for (size_t s = 0; s < threads; ++s) {
    AttentionSlotBuffers& b = attention_slots[s];
    self_slots[s] = {b.scores.data(), self_ld, b.p.data(), b.inv_sum.data()};
    cross_slots[s] = {b.scores.data(), cross_ld, b.p.data(), b.inv_sum.data()};
  }
}

void SelfAttention(const AttentionWeights& w, const LayerNorm& norm, const RotaryTable& rotary,
                   int num_heads, const ConstMatrixRef& h, LayerBuffers& buf) {
  const int d = w.out_proj.out;
  const int rows = static_cast<int>(h.rows());
  const int64_t hs = h.outerStride(), xs = buf.xn.outerStride(), rs = buf.rot.outerStride();
  const float* hd = h.data();
  float* x = buf.xn.data();
  float* rot = buf.rot.data();
  auto norm_rotate = [&](int64_t r0, int64_t r1) {
    norm.ApplyRows(hd + r0 * hs, hs, r1 - r0, x + r0 * xs, xs);
    rotary.Apply(x + r0 * xs, xs, static_cast<int>(r1 - r0), static_cast<int>(r0), rot + r0 * rs,
                 rs);
  };
  if (w.out_proj.precision() == ops::Precision::kBf16) {  // bf16 activations between the GEMMs
    ops::Bf16* qk = buf.qk_bf16.data();
    const ops::DenseJob jobs[] = {w.qk().Bf16Job(rot, rs, nullptr, nullptr, 0, qk),
                                  w.v().Bf16Job(x, xs, nullptr, nullptr, 0, buf.v_bf16.data())};
    ops::DenseBf16Rows(jobs, 2, rows, ops::MakeRowPrologue(norm_rotate), buf.gemm);
    ops::MultiHeadAttentionBf16(qk, 2 * d, qk + d, 2 * d, buf.v_bf16.data(), d, rows, rows, d,
                                num_heads, buf.self_slots.data(), buf.attn, buf.attn_bf16.data(),
                                buf.gemm);
    w.out_proj.ApplyBf16(nullptr, 0, buf.attn_bf16.data(), buf.sub.data(), buf.sub.outerStride(),
                         nullptr, rows, buf.gemm);
    return;
  }
  buf.gemm.pool().ForRowBlocks(rows, kRowBlock,
                               [&](int64_t r0, int64_t r1, int) { norm_rotate(r0, r1); });
  w.qk().Apply(buf.rot, buf.qk, buf.gemm);  // one GEMM for Q|K (rows [Wq; Wk] are contiguous)
  w.v().Apply(buf.xn, buf.v, buf.gemm);
  ops::MultiHeadAttention(buf.qk.leftCols(d), buf.qk.rightCols(d), buf.v, buf.v.topRows(0),
                          buf.v.topRows(0), num_heads, buf.self_slots.data(), buf.attn, buf.gemm);
  w.out_proj.Apply(buf.attn, buf.sub, buf.gemm);
}

}  // namespace lodge::nn
