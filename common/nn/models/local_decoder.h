// LocalDecoder: the LODGE local (fine) network, `Refine_DanceDecoder` of the official code,
// forward pass in float32 with Eigen. Spec: lodge-inference.md §2.1, §2.3 (and §0.1), §1.9.
//
// The global architecture (global_decoder.h) with seq_len = 256 music tokens and:
//   (a) a genre style token: head_genre(shared(z)) of MappingNet, z = style_noise (style_dim =
//       256 values, drawn fresh by the caller for every pass), appended to the memory:
//       mem = LN_cond([music (256) | 2 time tokens | style]) (259, D), rotary positions 0..258;
//   (b) 9 FiLM decoder layers (seqTransDecoder.stack.0..8, the official construction bug);
//   (c) the refine tail out = y + refine_final_layer1(refine_input_projection1(y)),
//       y = final_layer(h). refine_cond_projection1 / refine_norm_cond1 are unused (spec §2.3c).
//
// Weights: the bundle's "local.<key>" tensors: those listed in global_decoder.h plus
//   mapping.shared.{0,2}.*, mapping.unshared.{g}.{0,2}.* (g < num_genres),
//   refine_input_projection1.*, refine_final_layer1.*.
//
// Thread-safety: as GlobalDecoder (immutable, shared; scratch per thread).
#ifndef LODGE_COMMON_NN_MODELS_LOCAL_DECODER_H_
#define LODGE_COMMON_NN_MODELS_LOCAL_DECODER_H_

#include "common/base/tensor.h"
#include "common/nn/models/decoder_core.h"
#include "common/nn/models/decoder_model.h"

namespace lodge::nn {

// Load, config, NewScratch, EncodeMusic, null_context, PrepareSteps: decoder_model.h.
class LocalDecoder : public DecoderModel<LocalDecoder, DecoderCore::Kind::kLocal> {
 public:
  // One pass. As GlobalDecoder::Forward, plus genre in [0, num_genres) and style_noise: the
  // style_dim (256) values z of this pass (official: a fresh torch.randn(B, 256) per forward,
  // uncond pass first; stream 2 of lodge::random).
  void Forward(ConstMatrixMap x_t, int t, const MusicContext* music, int genre,
               const float* style_noise, DecoderScratch& scratch, MatrixMap out) const {
    core_.Forward(x_t, t, music, style_noise, genre, scratch, out);
  }

 private:
  friend class DecoderModel<LocalDecoder, DecoderCore::Kind::kLocal>;
  LocalDecoder() = default;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_LOCAL_DECODER_H_
