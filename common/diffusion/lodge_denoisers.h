// Denoiser adapters over the two LODGE networks (common/nn): GlobalDenoiser wraps
// nn::GlobalDecoder (DanceDecoder: no genre, no style noise), LocalDenoiser wraps
// nn::LocalDecoder (Refine_DanceDecoder: genre kept in both passes, style noise per pass).
// SetMusic() encodes one window's music once (step-invariant, nn::MusicContext); every Predict
// of that window reuses it. The unconditional pass uses the network's null context.
//
// Buffers: the network scratch is allocated once by the constructor for `frames` rows and
// reused for every window and step. A music context is built per window (SetMusic). `threads`:
// the intra-op threads of one Predict (nn::DecoderScratch; the result does not depend on it).
//
// Thread safety: one adapter per thread; the wrapped network is shared and immutable.
#ifndef LODGE_COMMON_DIFFUSION_LODGE_DENOISERS_H_
#define LODGE_COMMON_DIFFUSION_LODGE_DENOISERS_H_

#include "common/diffusion/denoiser.h"
#include "common/nn/models/global_decoder.h"
#include "common/nn/models/local_decoder.h"

namespace lodge::diffusion {

class GlobalDenoiser final : public Denoiser {
 public:
  GlobalDenoiser(const nn::GlobalDecoder& net, int frames, int threads = 1);
  // music: (config().seq_len, config().cond_dim) row-major.
  void SetMusic(const float* music);
  int frames() const override { return frames_; }
  int channels() const override { return net_.config().nfeats; }
  int style_dim() const override { return 0; }
  void Predict(const float* x_t, int t, bool conditional, const float* style_noise,
               float* out) override;
  void PrepareSteps(const std::vector<int>& timesteps) override;

 private:
  const nn::GlobalDecoder& net_;
  int frames_;
  nn::DecoderScratch scratch_;
  nn::MusicContext music_;
};

class LocalDenoiser final : public Denoiser {
 public:
  LocalDenoiser(const nn::LocalDecoder& net, int frames, int threads = 1);
  // music: (config().seq_len, config().cond_dim); genre in [0, num_genres).
  void SetWindow(const float* music, int genre);
  int frames() const override { return frames_; }
  int channels() const override { return net_.config().nfeats; }
  int style_dim() const override { return net_.config().style_dim; }
  void Predict(const float* x_t, int t, bool conditional, const float* style_noise,
               float* out) override;
  void PrepareSteps(const std::vector<int>& timesteps) override;

 private:
  const nn::LocalDecoder& net_;
  int frames_;
  int genre_ = 0;
  nn::DecoderScratch scratch_;
  nn::MusicContext music_;
};

}  // namespace lodge::diffusion

#endif  // LODGE_COMMON_DIFFUSION_LODGE_DENOISERS_H_
