// DecoderCore: the network shared by GlobalDecoder (DanceDecoder) and LocalDecoder
// (Refine_DanceDecoder): weights, the step-invariant caches and the forward pass (spec §2.1-2.3).
// Use it through global_decoder.h / local_decoder.h; this header documents the implementation.
//
// Forward(x_t (L, nfeats), t, ctx, style noise z (local), genre (local)):
//   h      = input_projection(x_t)                                            (L, D)
//   h_t    = Mish(time_mlp.1(sinusoid(t)))                                     (4D)
//   f      = to_time_cond(h_t) + ctx.film_hidden                               (D)
//   tail   = LN_cond([to_time_tokens(h_t) as 2 rows (| mapping(z, genre))])     (2|3, D)
//   memory = [ctx.memory_music (Lc rows, LN_cond applied per token) ; tail], rotary positions
//            0..Lc+n_tail-1; K/V of the music rows come cached in ctx per layer
//   h      = FilmDecoderLayer_i(h, memory, Mish(f)) for every layer i
//   y      = final_layer(h);  local: y += refine_final_layer1(refine_input_projection1(y))
//
// Step-invariant work and where it lives: music encoder, pooled projection, LN_cond of the music
// rows and their per-layer K/V projections -> MusicContext (once per window; the unconditional
// one once per model at Load). Per pass: everything that depends on x_t, t or the style noise,
// except the prefix that depends on x_t alone (h = input_projection(x_t) and layer 0's
// self-attention sublayer): the scratch keeps the last one, and a pass whose x_t is bit for bit
// the previous pass's (the cond pass after the uncond one of a guided step) reuses it.
// Thread-safety: immutable after Load; Forward/EncodeMusic are const and re-entrant given
// distinct scratches.
#ifndef LODGE_COMMON_NN_MODELS_DECODER_CORE_H_
#define LODGE_COMMON_NN_MODELS_DECODER_CORE_H_

#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/layers/encoder_layer.h"
#include "common/nn/layers/film_decoder_layer.h"
#include "common/nn/layers/linear.h"
#include "common/nn/layers/rotary.h"
#include "common/nn/models/decoder_state.h"

namespace lodge::nn {

class DecoderCore {
 public:
  enum class Kind { kGlobal, kLocal };
  // Number of decoder-memory rows after the music tokens: 2 time tokens (+ style token).
  static constexpr int kNumTimeTokens = 2;  // to_time_tokens, spec §2.1

  DecoderCore() = default;
  // Reads the "global." (kGlobal) or "local." (kLocal) tensors; keep_alive (may be null) is held
  // for the decoder's lifetime. Errors name the offending tensor or config field.
  // precision kBf16: the weights of every multi-row product (input/output projections,
  // attention in/out projections, feed-forward) get a bf16 copy owned here, and their fp32
  // pages in the mapped bundle are released (Bundle::ReleasePages) so that resident memory does
  // not hold both; FiLM, time and style MLPs (one-row products) stay fp32.
  Status Load(const bundle::Bundle& bundle, Kind kind,
              std::shared_ptr<const bundle::Bundle> keep_alive,
              ops::Precision precision = ops::Precision::kFp32);

  const bundle::NetworkConfig& config() const { return config_; }
  int num_tail() const { return kind_ == Kind::kLocal ? kNumTimeTokens + 1 : kNumTimeTokens; }

  DecoderScratch NewScratch(int rows, int threads = 1,
                            ops::GemmBackend backend = ops::GemmBackend::kOneDnn) const;
  MusicContext EncodeMusic(ConstMatrixMap music, const Observer* observer) const;
  const MusicContext& null_context() const { return null_context_; }
  // Fills the scratch's step cache (decoder_state.h) for every (t, context) pair of
  // timesteps x contexts (nullptr: the unconditional context), replacing earlier entries. At
  // most kMaxStepCacheEntries pairs (more is a contract violation; samplers with more steps
  // do not prepare). Allocates (once per window, before the step loop).
  static constexpr int kMaxStepCacheEntries = 256;
  void PrepareSteps(const std::vector<int>& timesteps,
                    const std::vector<const MusicContext*>& contexts, DecoderScratch& s) const;
  void Forward(ConstMatrixMap x_t, int t, const MusicContext* music, const float* style_noise,
               int genre, DecoderScratch& scratch, MatrixMap out) const;

 private:
  struct MappingHead {
    Linear l0, l2;
  };
  // From the music-token rows (Lc, D) (encoder output or null_cond_embed): pooled projection,
  // LN_cond rows and per-layer K/V.
  void FillContext(const MatrixRM& tokens, MusicContext& ctx) const;
  // Time path for m timesteps (rows): emb (m, D) sinusoids -> hidden = Mish(time_mlp) (m, 4D)
  // -> vec = to_time_cond (m, D), tokens = to_time_tokens (m, 2D).
  void TimeRows(const int* ts, int m, MatrixRM& emb, MatrixRM& hidden, MatrixRM& vec,
                MatrixRM& tokens, ops::GemmWorkspace& ws) const;
  // film_in (m, D) = Mish(vec + film_hidden); film (m, num_layers * 6D): every layer's FiLM
  // vectors (FilmDecoderLayer::FilmVectors), layer i at columns [6Di, 6D(i+1)).
  void FilmRows(const MatrixRM& vec, const MusicContext& ctx, MatrixRM& film_in, MatrixRef film,
                ops::GemmWorkspace& ws) const;
  void ConvertWeightsToBf16(const bundle::Bundle& bundle);
  bool bf16() const {
    return !decoder_.empty() &&
           decoder_[0].cross_attn.out_proj.precision() == ops::Precision::kBf16;
  }
  // bf16: the scratch's bf16 cross-attention K/V entry of ctx (DecoderScratch::CrossKv), its
  // music rows filled when ctx was not one of the two entries.
  DecoderScratch::CrossKv& CrossKvFor(const MusicContext& ctx, DecoderScratch& s) const;

  Kind kind_ = Kind::kGlobal;
  std::string prefix_;
  bundle::NetworkConfig config_;
  std::shared_ptr<const bundle::Bundle> keep_alive_;

  RotaryTable rotary_;
  Linear time_mlp_, to_time_cond_, to_time_tokens_, input_projection_, cond_projection_;
  LayerNorm norm_cond_, pooled_norm_;
  Linear pooled_l1_, pooled_l3_;
  std::vector<EncoderLayer> encoder_;
  std::vector<FilmDecoderLayer> decoder_;
  Linear final_layer_;
  // Local only.
  Linear mapping_shared0_, mapping_shared2_;
  std::vector<MappingHead> mapping_heads_;
  Linear refine_input_, refine_final_;

  MusicContext null_context_;
  std::vector<ops::Bf16> bf16_weights_;  // the bf16 copies (kBf16), Linear::weight_bf16 views
  // Their packed blocks (kBf16, where the CPU's inner product is brgemm), one per Linear,
  // Linear::weight_packed views; empty entries where packing is not available.
  std::vector<ops::PackedBf16Weight> packed_weights_;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_DECODER_CORE_H_
