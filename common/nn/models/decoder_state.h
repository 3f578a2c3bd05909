// Per-window and per-request state of the two LODGE networks (spec §2, §1.9).
//
// MusicContext: everything that depends only on one window's music (step-invariant), made by
//   GlobalDecoder/LocalDecoder::EncodeMusic once per window and reused by every diffusion step:
//     memory_music  (Lc, D)  LN_cond(cond_encoder(cond_projection(music))), the music rows of the
//                            cross-attention memory (LayerNorm is per token, so these rows do not
//                            depend on t or on the style token)
//     pooled_projection (1, D) non_attn_cond_projection(mean over tokens)  (golden intermediate)
//     film_hidden   (1, D)   what is added to t_vec: pooled_projection (cond) or null_cond_hidden
//     keys[i], values[i] (Lc, D) decoder layer i's cross-attention K = rot(memory_music) W_k^T +
//     b_k
//                            (rotary positions 0..Lc-1) and V = memory_music W_v^T + b_v
//   The unconditional context (from null_cond_embed / null_cond_hidden) is built once per model.
//   id(): a process-unique number given at construction (copies share it), the key of the
//   scratch's step cache. Immutable after construction; may be shared between threads. Lc =
//   config.seq_len, D = config.latent_dim. Memory: (2 * num_layers + 1) * Lc * D floats (local 10
//   MB, global 36 MB).
//
// DecoderScratch: the mutable buffers of one Forward call, sized once for (rows, seq_len) by
//   Decoder::NewScratch(rows, threads) (which also makes the window's GEMM workspace and its
//   intra-op threads, ops/gemm.h) and reused for every step of a request. The first Forward
//   creates the GEMM primitives of its shapes (once per scratch); later calls allocate no buffer
//   of ours (tests/nn: malloc counter). The GEMM library still does, inside each call: oneDNN
//   2.6.3's gemm driver takes its packing buffers from posix_memalign (ops/gemm.h), at most one
//   per library call (gemm_library_calls(); the tests hold that bound). Move-only.
//   Not thread-safe: one scratch per window. Memory (bf16 precision, local full size): 8.5 MB
//   for the cross-attention K/V of two contexts (below).
//
// Step cache (DecoderCore::PrepareSteps): the per-step products that depend only on (t, music
//   context), not on x_t or the style noise: the two time tokens (2D) and every layer's three
//   FiLM (scale | shift) vectors (num_layers * 3 * 2D). A sampler knows its timesteps before the
//   first step, so it computes them for all (t, context) pairs of a window in one batched GEMM
//   per weight (each one-row weight read once per window instead of once per pass: 113 MB per
//   local pass at full size). Forward uses an entry when (t, context id) matches, else computes
//   the same values for its one row. Both use the same Dense call, but with a different row
//   count, so a cached and an uncached pass may differ in the last bits (each is deterministic
//   and thread-count invariant; the samplers always prepare). Memory: entries * (2 + 6 *
//   num_layers) * D floats (local DDIM-50, cond + uncond: 11 MB).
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

#include <cstdint>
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
  uint64_t id() const { return id_; }

 private:
  friend class DecoderCore;
  uint64_t id_ = 0;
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
  // GEMM library calls made through this scratch so far (ops::GemmWorkspace::library_calls).
  int64_t gemm_library_calls() const { return layer_.gemm.library_calls(); }

 private:
  friend class DecoderCore;
  int rows_ = 0;
  Observer observer_;
  MatrixRM h_;          // (rows, D) token stream
  LayerBuffers layer_;  // per-layer work buffers
  // Tail of the memory (2 time tokens (+ style token)): raw, normalized, rotated (n_tail, D).
  MatrixRM tail_raw_, tail_, tail_rot_;
  MatrixRM full_memory_;  // (Lc + n_tail, D), filled only for the observer
  // Timestep embedding (D), time MLP (4D), t_vec (D), time tokens (2D), FiLM input (D): (1, ·).
  MatrixRM t_emb_, t_hidden_, t_vec_, t_tokens_, film_in_;
  RowVectorF style_a_, style_b_;  // MappingNet hidden (D)
  // FiLM vectors of an uncached pass (1, num_layers * 3 * 2D): layer i, block k at (3i + k) 2D.
  MatrixRM film_;
  // Step cache: keys (t, context id) and their rows of time tokens (2D) and FiLM vectors.
  struct StepKey {
    int t;
    uint64_t context;
  };
  std::vector<StepKey> step_keys_;
  MatrixRM step_tokens_, step_film_;
  // Output head: final layer (rows, nfeats), refine projection (rows, D).
  MatrixRM y_, refine_;
  // The pass prefix that depends on x_t alone (DecoderCore::Forward): the x_t it was computed
  // for (rows, nfeats), h = input_projection(x_t) and layer 0's self-attention output (rows, D).
  struct Prefix {
    const DecoderCore* core = nullptr;  // null: nothing saved
    MatrixRM x_t, h, sub;
  };
  Prefix prefix_;
  // bf16 precision: the cross-attention memory K and V in bf16 of the two contexts last used
  // (the passes of a guided step alternate between the window's and the unconditional one),
  // every layer's (Lc + n_tail, D) rows at layer * (Lc + n_tail) * D, the music rows rounded from
  // the context's keys_ / values_ when the context first comes (once per window), the tail rows
  // written by each pass (FilmDecoderLayer, CrossMemory).
  struct CrossKv {
    uint64_t context = 0;  // MusicContext::id(); 0: empty
    std::vector<ops::Bf16> k, v;
  };
  CrossKv cross_kv_[2];
  int cross_kv_last_ = 0;  // the entry used last
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_DECODER_STATE_H_
