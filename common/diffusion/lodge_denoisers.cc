#include "common/diffusion/lodge_denoisers.h"

namespace lodge::diffusion {

GlobalDenoiser::GlobalDenoiser(const nn::GlobalDecoder& net, int frames, int threads)
    : net_(net), frames_(frames), scratch_(net.NewScratch(frames, threads)) {}

void GlobalDenoiser::SetMusic(const float* music) {
  music_ = net_.EncodeMusic(ConstMatrixMap(music, net_.config().seq_len, net_.config().cond_dim));
}

void GlobalDenoiser::Predict(const float* x_t, int t, bool conditional,
                             const float* /*style_noise*/, float* out) {
  const int c = channels();
  net_.Forward(ConstMatrixMap(x_t, frames_, c), t, conditional ? &music_ : nullptr, scratch_,
               MatrixMap(out, frames_, c));
}

LocalDenoiser::LocalDenoiser(const nn::LocalDecoder& net, int frames, int threads)
    : net_(net), frames_(frames), scratch_(net.NewScratch(frames, threads)) {}

void LocalDenoiser::SetWindow(const float* music, int genre) {
  music_ = net_.EncodeMusic(ConstMatrixMap(music, net_.config().seq_len, net_.config().cond_dim));
  genre_ = genre;
}

void LocalDenoiser::Predict(const float* x_t, int t, bool conditional, const float* style_noise,
                            float* out) {
  const int c = channels();
  net_.Forward(ConstMatrixMap(x_t, frames_, c), t, conditional ? &music_ : nullptr, genre_,
               style_noise, scratch_, MatrixMap(out, frames_, c));
}

void GlobalDenoiser::PrepareSteps(const std::vector<int>& timesteps) {
  net_.PrepareSteps(timesteps, {nullptr, &music_}, scratch_);
}

void LocalDenoiser::PrepareSteps(const std::vector<int>& timesteps) {
  net_.PrepareSteps(timesteps, {nullptr, &music_}, scratch_);
}

}  // namespace lodge::diffusion
