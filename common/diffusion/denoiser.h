// The sampler's view of a network: one x0 prediction per call, for one window whose music (and,
// for the local network, genre) was bound when the Denoiser was made. Samplers are written
// against this interface so their update rule, pasting and guidance can be unit-tested with a
// fake; the real adapters over nn::GlobalDecoder / nn::LocalDecoder are in lodge_denoisers.h.
//
// Shapes: x_t and out are (frames(), channels()) row-major float32; style_noise is style_dim()
// floats (the local network's per-forward z; null when style_dim() == 0).
//
// Thread safety: a Denoiser owns per-window mutable scratch; one thread at a time.
#ifndef LODGE_COMMON_DIFFUSION_DENOISER_H_
#define LODGE_COMMON_DIFFUSION_DENOISER_H_

#include <vector>

namespace lodge::diffusion {

class Denoiser {
 public:
  virtual ~Denoiser() = default;
  virtual int frames() const = 0;
  virtual int channels() const = 0;
  virtual int style_dim() const = 0;
  // One forward pass at integer timestep t: conditional = false drops the music (the official
  // cond_drop_prob = 1 pass: null_cond_embed / null_cond_hidden; the local genre is kept).
  virtual void Predict(const float* x_t, int t, bool conditional, const float* style_noise,
                       float* out) = 0;
  // Announces the timesteps of the coming Predict calls (both passes) so that an adapter can
  // compute their step-invariant work in one batch (nn::DecoderCore::PrepareSteps). Optional:
  // Predict stays correct without it. Valid until the window changes.
  virtual void PrepareSteps(const std::vector<int>& /*timesteps*/) {}
};

}  // namespace lodge::diffusion

#endif  // LODGE_COMMON_DIFFUSION_DENOISER_H_
