// DecoderModel<Derived, kind>: what GlobalDecoder and LocalDecoder share -- loading from a
// bundle, the config, per-request scratch, the music encoding and the step cache, all forwarded
// to one DecoderCore (decoder_core.h). Each network adds only its own Forward (the local one
// takes a genre and style noise). Use it through global_decoder.h / local_decoder.h.
//
// Thread-safety: immutable after Load; share one instance between threads. Each thread (request)
//   uses its own DecoderScratch (NewScratch) and its own MusicContext per window.
#ifndef LODGE_COMMON_NN_MODELS_DECODER_MODEL_H_
#define LODGE_COMMON_NN_MODELS_DECODER_MODEL_H_

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/models/decoder_core.h"
#include "common/nn/models/decoder_state.h"

namespace lodge::nn {

template <typename Derived, DecoderCore::Kind kKind>
class DecoderModel {
 public:
  // Errors (NotFound / InvalidArgument) name the missing or mis-shaped tensor.
  // precision kBf16: the large GEMM weights are converted to bf16 at load (ops/gemm.h).
  // The decoder holds views into the mapped bundle: this overload keeps the bundle alive.
  static StatusOr<std::shared_ptr<const Derived>> Load(
      std::shared_ptr<const bundle::Bundle> bundle,
      ops::Precision precision = ops::Precision::kFp32) {
    if (bundle == nullptr) return InvalidArgumentError(std::string(kName) + "::Load: null bundle");
    const bundle::Bundle& ref = *bundle;
    return LoadFrom(ref, std::move(bundle), precision);
  }
  // The same; the caller keeps `bundle` alive as long as the decoder.
  static StatusOr<std::shared_ptr<const Derived>> Load(
      const bundle::Bundle& bundle, ops::Precision precision = ops::Precision::kFp32) {
    return LoadFrom(bundle, nullptr, precision);
  }

  const bundle::NetworkConfig& config() const { return core_.config(); }

  // Per-request buffers for Forward on `rows` frames (1 <= rows <= config().seq_len; the
  // global stage uses 104).
  // threads: the window's intra-op threads (ops/intra_op_pool.h; results do not depend on it).
  // backend: the GEMM library (ops/gemm.h; other than oneDNN only for `lodge bench`).
  DecoderScratch NewScratch(int rows, int threads = 1,
                            ops::GemmBackend backend = ops::GemmBackend::kOneDnn) const {
    return core_.NewScratch(rows, threads, backend);
  }

  // Step-invariant music encoding of one window. music: (seq_len, cond_dim). The observer, if
  // given, receives "cond_encoder" and "non_attn_cond_projection".
  MusicContext EncodeMusic(ConstMatrixMap music, const Observer* observer = nullptr) const {
    return core_.EncodeMusic(music, observer);
  }
  // The unconditional context (null_cond_embed / null_cond_hidden), built once at Load.
  const MusicContext& null_context() const { return core_.null_context(); }
  // Step cache for the coming passes at `timesteps` with each context (nullptr: unconditional);
  // see DecoderCore::PrepareSteps and decoder_state.h.
  void PrepareSteps(const std::vector<int>& timesteps,
                    const std::vector<const MusicContext*>& contexts, DecoderScratch& s) const {
    core_.PrepareSteps(timesteps, contexts, s);
  }

 protected:
  DecoderModel() = default;
  DecoderCore core_;

 private:
  static constexpr const char* kName =
      kKind == DecoderCore::Kind::kGlobal ? "GlobalDecoder" : "LocalDecoder";

  static StatusOr<std::shared_ptr<const Derived>> LoadFrom(
      const bundle::Bundle& bundle, std::shared_ptr<const bundle::Bundle> keep_alive,
      ops::Precision precision) {
    std::shared_ptr<Derived> decoder(new Derived());
    LODGE_RETURN_IF_ERROR(static_cast<DecoderModel&>(*decoder)
                              .core_.Load(bundle, kKind, std::move(keep_alive), precision)
                              .WithContext(kKind == DecoderCore::Kind::kGlobal
                                               ? "loading the global network"
                                               : "loading the local network"));
    return std::shared_ptr<const Derived>(std::move(decoder));
  }
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_MODELS_DECODER_MODEL_H_
