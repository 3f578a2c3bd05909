// GlobalDecoder: the LODGE global (coarse) network, `DanceDecoder` of the official code (the EDGE
// architecture), forward pass in float32 with Eigen. Spec: lodge-inference.md §2.1, §2.2, §1.9.
//
//   x_t (L, nfeats) -> input_projection -> 8 FiLM decoder layers (self-attn, cross-attn over the
//   memory LN_cond([music tokens (seq_len) | 2 time tokens]), feed-forward; rotary on the whole
//   token, memory positions restarting at 0) -> final_layer -> predicted x0 (L, nfeats), unclamped.
//   FiLM vector = to_time_cond(h_t) + c_hid; no final LayerNorm.
//
// Weights: the bundle's "global.<key>" tensors, <key> = the official state_dict key without
//   "DanceDecoder." (table in spec §2.4): null_cond_embed, null_cond_hidden, rotary.freqs,
//   time_mlp.1.*, to_time_cond.0.*, to_time_tokens.0.*, norm_cond.*, input_projection.*,
//   cond_projection.*, cond_encoder.{0,1}.{self_attn.{in_proj_*,out_proj.*},linear{1,2}.*,
//   norm{1,2}.*}, non_attn_cond_projection.{0,1,3}.*, seqTransDecoder.stack.{i}.{self_attn,
//   multihead_attn,linear1,linear2,norm1..3,film{1,2,3}.block.1}.*, final_layer.*.
//   The decoder holds views into the mapped bundle: the shared_ptr overload of Load keeps the
//   bundle alive; with the reference overload the caller must keep it alive.
//
// Thread-safety: immutable after Load; share one instance between threads. Each thread (request)
//   uses its own DecoderScratch (NewScratch) and its own MusicContext per window.
//
// Typical use per window (spec §1.7): ctx = EncodeMusic(music) once; then per DDIM step
//   Forward(x, t, nullptr, s, unc) and Forward(x, t, &ctx, s, cond).
#ifndef LODGE_COMMON_NN_MODELS_GLOBAL_DECODER_H_
#define LODGE_COMMON_NN_MODELS_GLOBAL_DECODER_H_

#include "common/base/tensor.h"
#include "common/nn/models/decoder_core.h"
#include "common/nn/models/decoder_model.h"

namespace lodge::nn {

// Load, config, NewScratch, EncodeMusic, null_context, PrepareSteps: decoder_model.h.
class GlobalDecoder : public DecoderModel<GlobalDecoder, DecoderCore::Kind::kGlobal> {
 public:
  // One pass. x_t: (rows, nfeats) with rows == scratch.rows(); t: integer timestep (0..999);
  // music == nullptr -> unconditional pass; out: (rows, nfeats) = predicted x0 (unclamped).
  // out may not alias x_t. Shape mismatches are contract violations (LODGE_CHECK).
  void Forward(ConstMatrixMap x_t, int t, const MusicContext* music, DecoderScratch& scratch,
               MatrixMap out) const {
    core_.Forward(x_t, t, music, /*style_noise=*/nullptr, /*genre=*/-1, scratch, out);
  }

 private:
  friend class DecoderModel<GlobalDecoder, DecoderCore::Kind::kGlobal>;
  GlobalDecoder() = default;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_GLOBAL_DECODER_H_
