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

#include <memory>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/models/decoder_core.h"
#include "common/nn/models/decoder_state.h"

namespace lodge::nn {

class LocalDecoder {
 public:
  // precision kBf16: the large GEMM weights are converted to bf16 at load (ops/gemm.h).
  static StatusOr<std::shared_ptr<const LocalDecoder>> Load(
      std::shared_ptr<const bundle::Bundle> bundle,
      ops::Precision precision = ops::Precision::kFp32);
  static StatusOr<std::shared_ptr<const LocalDecoder>> Load(
      const bundle::Bundle& bundle, ops::Precision precision = ops::Precision::kFp32);

  const bundle::NetworkConfig& config() const { return core_.config(); }
  // threads: the window's intra-op threads (ops/intra_op_pool.h; results do not depend on it).
  // backend: the GEMM library (ops/gemm.h; other than oneDNN only for `lodge bench`).
  DecoderScratch NewScratch(int rows, int threads = 1,
                            ops::GemmBackend backend = ops::GemmBackend::kOneDnn) const {
    return core_.NewScratch(rows, threads, backend);
  }
  MusicContext EncodeMusic(ConstMatrixMap music, const Observer* observer = nullptr) const {
    return core_.EncodeMusic(music, observer);
  }
  const MusicContext& null_context() const { return core_.null_context(); }
  // Step cache for the coming passes at `timesteps` with each context (nullptr: unconditional);
  // see DecoderCore::PrepareSteps and decoder_state.h.
  void PrepareSteps(const std::vector<int>& timesteps,
                    const std::vector<const MusicContext*>& contexts, DecoderScratch& s) const {
    core_.PrepareSteps(timesteps, contexts, s);
  }

  // One pass. As GlobalDecoder::Forward, plus genre in [0, num_genres) and style_noise: the
  // style_dim (256) values z of this pass (official: a fresh torch.randn(B, 256) per forward,
  // uncond pass first; stream 2 of lodge::random).
  void Forward(ConstMatrixMap x_t, int t, const MusicContext* music, int genre,
               const float* style_noise, DecoderScratch& scratch, MatrixMap out) const {
    core_.Forward(x_t, t, music, style_noise, genre, scratch, out);
  }

 private:
  LocalDecoder() = default;
  DecoderCore core_;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_LOCAL_DECODER_H_
