// Per-window and per-request state of the two LODGE networks (spec §2, §1.9).
//
// MusicContext: everything that depends only on one window's music (step-invariant), made by
//   GlobalDecoder/LocalDecoder::EncodeMusic once per window and reused by every diffusion step:
//     memory_music  (Lc, D)  LN_cond(cond_encoder(cond_projection(music))), the music rows of the
//                            cross-attention memory (LayerNorm is per token, so these rows do not
//                            depend on t or on the style token)
//     pooled_projection (1, D) non_attn_cond_projection(mean over tokens)  (golden intermediate)
//     film_hidden   (1, D)   what is added to t_vec: pooled_projection (cond) or null_cond_hidden
//     keys[i], values[i] (Lc, D) decoder layer i's cross-attention K = rot(memory_music) W_k^T + b_k
//                            (rotary positions 0..Lc-1) and V = memory_music W_v^T + b_v
//   The unconditional context (from null_cond_embed / null_cond_hidden) is built once per model.
//   Immutable after construction; may be shared between threads. Lc = config.seq_len, D =
//   config.latent_dim. Memory: (2 * num_layers + 1) * Lc * D floats (local 10 MB, global 36 MB).
//
// DecoderScratch: the mutable buffers of one Forward call, sized once for (rows, seq_len) by
//   Decoder::NewScratch(rows, threads) (which also makes the window's GEMM workspace and its
//   intra-op threads, ops/gemm.h) and reused for every step of a request. The first Forward
//   creates the GEMM primitives of its shapes (once per scratch); later calls allocate no buffer
//   (tests/nn: malloc counter; oneDNN's execute makes a few < 1 KiB argument maps). Move-only.
//   Not thread-safe: one scratch per window.
//
// Observer: optional debug hook receiving named intermediates as (rows, cols) row-major views,
//   valid only during the callback. Names are those of the golden READMEs (module paths of the
//   official code): "input_projection", "cond_encoder", "non_attn_cond_projection", "time_mlp",
//   "to_time_cond", "to_time_tokens" (2, D), "mapping" (local), "norm_cond" (Lc+2(+1), D),
//   "seqTransDecoder.stack.<i>.self_attn.query_rotated", "seqTransDecoder.stack.<i>.self_attn.out",
//   "seqTransDecoder.stack.<i>", "seqTransDecoder", "final_layer", "refine_input_projection1"
//   (local). In the unconditional pass "non_attn_cond_projection" is the projection of
//   null_cond_embed (computed, then replaced by null_cond_hidden, as the official code does).
#ifndef LODGE_COMMON_NN_MODELS_DECODER_STATE_H_
#define LODGE_COMMON_NN_MODELS_DECODER_STATE_H_

#include <functional>
#include <string_view>
#include <vector>

#include "common/base/tensor.h"
#include "common/nn/layers/attention_layer.h"

namespace lodge::nn {

using Observer = std::function<void(std::string_view name, ConstMatrixMap value)>;

class DecoderCore;

class MusicContext {
 public:
  MusicContext() = default;
  int seq_len() const { return static_cast<int>(memory_music_.rows()); }
  bool empty() const { return memory_music_.size() == 0; }
  const MatrixRM& memory_music() const { return memory_music_; }
  const RowVectorF& pooled_projection() const { return pooled_projection_; }
  const RowVectorF& film_hidden() const { return film_hidden_; }

 private:
  friend class DecoderCore;
  MatrixRM memory_music_;
  RowVectorF pooled_projection_;
  RowVectorF film_hidden_;
  std::vector<MatrixRM> keys_;
  std::vector<MatrixRM> values_;
};

class DecoderScratch {
 public:
  DecoderScratch() = default;
  int rows() const { return rows_; }
  // Installs (or, with an empty function, removes) the debug observer for later Forward calls.
  void set_observer(Observer observer) { observer_ = std::move(observer); }
  const Observer& observer() const { return observer_; }

 private:
  friend class DecoderCore;
  int rows_ = 0;
  Observer observer_;
  MatrixRM h_;             // (rows, D) token stream
  LayerBuffers layer_;     // per-layer work buffers
  // Tail of the memory (2 time tokens (+ style token)): raw, normalized, rotated (n_tail, D).
  MatrixRM tail_raw_, tail_, tail_rot_;
  MatrixRM full_memory_;   // (Lc + n_tail, D), filled only for the observer
  // Timestep embedding (D), time MLP (4D), t_vec (D), time tokens (2D), FiLM input (D).
  RowVectorF t_emb_, t_hidden_, t_vec_, t_tokens_, film_in_;
  RowVectorF style_a_, style_b_;  // MappingNet hidden (D)
  // Output head: final layer (rows, nfeats), refine projection (rows, D).
  MatrixRM y_, refine_;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_DECODER_STATE_H_
