#include "common/diffusion/sampler.h"

#include <algorithm>
#include <cmath>

namespace lodge::diffusion {
namespace {

// p_mean_variance "guidance clipping": below 0.1 * n_timestep the weight is min(w, 1).
constexpr double kDdpmLowGuidanceFraction = 0.1;
// inpaint_soft_ddim compares the timestep with 50 * (1 - soft) (a step count used as a timestep).
constexpr double kDdimSoftThresholdScale = 50.0;
// inpaint_soft_ddim ramps w over linspace(0, 2 * guidance_weight, K), clipped at guidance_weight.
constexpr double kRampEndFactor = 2.0;
// Up to this many steps the sampler announces its timesteps (Denoiser::PrepareSteps: two
// contexts per step within nn::DecoderCore::kMaxStepCacheEntries = 256). DDPM's 1000 steps
// run unprepared.
constexpr int kMaxPreparedSteps = 128;

}  // namespace

std::vector<int> DdimTimesteps(int steps, int num_timesteps) {
  // torch.linspace(start, end, n) in float32: start + i*step for i < n/2, end - (n-1-i)*step after.
  const int n = steps + 1;
  const float start = -1.0f, end = static_cast<float>(num_timesteps - 1);
  const float step = (end - start) / static_cast<float>(n - 1);
  std::vector<int> t(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const float v = i < n / 2 ? start + static_cast<float>(i) * step
                              : end - static_cast<float>(n - 1 - i) * step;
    t[static_cast<size_t>(n - 1 - i)] = static_cast<int>(v);  // .int() truncates toward zero
  }
  return t;
}

float GuidanceWeight(const SamplerOptions& o, int step, int total_steps, int t, int num_timesteps) {
  switch (o.guidance) {
    case GuidanceSchedule::kConstant:
      return o.guidance_weight;
    case GuidanceSchedule::kRamp: {
      // np.linspace(0, 2w, K)[k] = k * (2w / (K - 1)) in float64, clipped at w, then used as a
      // float32 scalar by torch.
      const double end = kRampEndFactor * o.guidance_weight;
      const double v = total_steps > 1
                           ? (step == total_steps - 1 ? end : step * (end / (total_steps - 1)))
                           : 0.0;
      return static_cast<float>(std::min<double>(v, o.guidance_weight));
    }
    case GuidanceSchedule::kDdpmClip:
      return t < kDdpmLowGuidanceFraction * num_timesteps ? std::min(o.guidance_weight, 1.0f)
                                                          : o.guidance_weight;
  }
  return o.guidance_weight;
}

Sampler::Sampler(int frames, int channels, int style_dim)
    : frames_(frames),
      channels_(channels),
      style_dim_(style_dim),
      size_(static_cast<int64_t>(frames) * channels),
      x_(static_cast<size_t>(size_)),
      x0_(static_cast<size_t>(size_)),
      unc_(static_cast<size_t>(size_)),
      cond_(static_cast<size_t>(size_)),
      z_(static_cast<size_t>(size_)),
      q_(static_cast<size_t>(size_)),
      style_(static_cast<size_t>(std::max(style_dim, 0))) {}

int Sampler::NumSteps(const SamplerOptions& options, int num_timesteps) {
  return options.kind == SamplerKind::kDdim ? options.steps : num_timesteps;
}

void Sampler::GuidedX0(Denoiser& d, const random::NoiseKey& noise, int step, int t, float w,
                       bool clip) {
  const float* style = nullptr;
  if (style_dim_ > 0) {
    random::FillNoise(noise, random::NoiseStream::kStyle, 2 * int64_t{step}, style_dim_,
                      style_.data());
    style = style_.data();
  }
  d.Predict(x_.data(), t, /*conditional=*/false, style, unc_.data());
  if (w == 0.0f) {
    // unc + (cond - unc) * 0 == unc for finite outputs: the conditional pass cannot change x0.
    std::copy(unc_.begin(), unc_.end(), x0_.begin());
  } else {
    if (style_dim_ > 0) {
      random::FillNoise(noise, random::NoiseStream::kStyle, 2 * int64_t{step} + 1, style_dim_,
                        style_.data());
    }
    d.Predict(x_.data(), t, /*conditional=*/true, style, cond_.data());
    for (int64_t i = 0; i < size_; ++i) x0_[i] = unc_[i] + (cond_[i] - unc_[i]) * w;
  }
  if (clip)
    for (float& v : x0_) v = std::clamp(v, -1.0f, 1.0f);
}

Status Sampler::Run(const DiffusionSchedule& schedule, Denoiser& denoiser,
                    const SamplerOptions& options, const Constraint* constraint,
                    const random::NoiseKey& noise, float* out, const StepObserver& observer) {
  LODGE_RETURN_IF_ERROR(ValidateSamplerOptions(options));
  if (denoiser.frames() != frames_ || denoiser.channels() != channels_ ||
      denoiser.style_dim() != style_dim_)
    return InvalidArgumentError("sampler: denoiser shape differs from the sampler's buffers");
  if (constraint != nullptr) {
    if (constraint->frames != frames_ || constraint->channels != channels_)
      return InvalidArgumentError("sampler: constraint is " + std::to_string(constraint->frames) +
                                  "x" + std::to_string(constraint->channels) + ", window is " +
                                  std::to_string(frames_) + "x" + std::to_string(channels_));
    LODGE_RETURN_IF_ERROR(ValidateConstraint(*constraint, "sampler constraint"));
  }
  LODGE_RETURN_IF_ERROR(schedule.Validate("sampler schedule"));
  random::FillNoise(noise, random::NoiseStream::kInitial, 0, size_, x_.data());
  Status status = options.kind == SamplerKind::kDdim
                      ? RunDdim(schedule, denoiser, options, constraint, noise, out, observer)
                      : RunDdpm(schedule, denoiser, options, constraint, noise, out, observer);
  LODGE_RETURN_IF_ERROR(status);
  if (constraint != nullptr)
    PasteRows(constraint->mask.pinned_rows, constraint->mask.dims, constraint->value.data(),
              channels_, out);
  return OkStatus();
}

Status Sampler::RunDdim(const DiffusionSchedule& s, Denoiser& d, const SamplerOptions& o,
                        const Constraint* c, const random::NoiseKey& noise, float* out,
                        const StepObserver& observer) {
  const std::vector<int> times = DdimTimesteps(o.steps, s.num_timesteps);
  const double soft_threshold = kDdimSoftThresholdScale * (1.0 - static_cast<double>(o.soft));
  // The cond and uncond passes of every step: their step-invariant work in one batch.
  if (o.steps <= kMaxPreparedSteps) d.PrepareSteps({times.begin(), times.begin() + o.steps});
  for (int k = 0; k < o.steps; ++k) {
    const int t = times[static_cast<size_t>(k)], t_next = times[static_cast<size_t>(k) + 1];
    const float w = GuidanceWeight(o, k, o.steps, t, s.num_timesteps);
    GuidedX0(d, noise, k, t, w, o.clip_x0);
    if (observer && !observer({k, o.steps, t, w, x_.data(), x0_.data()}))
      return CancelledError("sampler: cancelled at DDIM step " + std::to_string(k));
    if (t_next < 0) {
      std::copy(x0_.begin(), x0_.end(), out);
      return OkStatus();
    }
    const float sra = s.sqrt_recip_alphas_cumprod[static_cast<size_t>(t)];
    const float srm1 = s.sqrt_recipm1_alphas_cumprod[static_cast<size_t>(t)];
    const float a = s.alphas_cumprod[static_cast<size_t>(t)];
    const float an = s.alphas_cumprod[static_cast<size_t>(t_next)];
    const float sigma = o.eta * std::sqrt((1.0f - a / an) * (1.0f - an) / (1.0f - a));
    // 1 - a' - sigma^2 = (1 - a')(a/a' - a)/(1 - a) >= 0, but when a/a' is below float32
    // resolution (few steps: t = 999 -> 665) it rounds to a tiny negative number and torch's
    // sqrt gives NaN. Clamping at 0 changes nothing where the official 50-step run is finite.
    const float cc = std::sqrt(std::max(0.0f, 1.0f - an - sigma * sigma));
    const float san = std::sqrt(an);
    random::FillNoise(noise, random::NoiseStream::kStep, k, size_, z_.data());
    for (int64_t i = 0; i < size_; ++i) {
      const float eps = (sra * x_[i] - x0_[i]) / srm1;
      x_[i] = x0_[i] * san + cc * eps + sigma * z_[i];
    }
    if (c != nullptr) {
      if (t > soft_threshold)
        PasteRows(c->mask.soft_rows, c->mask.dims, c->value.data(), channels_, x_.data());
      PasteRows(c->mask.hard_rows, c->mask.dims, c->value.data(), channels_, x_.data());
    }
  }
  return InternalError("sampler: DDIM timesteps did not end at -1");
}

Status Sampler::RunDdpm(const DiffusionSchedule& s, Denoiser& d, const SamplerOptions& o,
                        const Constraint* c, const random::NoiseKey& noise, float* out,
                        const StepObserver& observer) {
  const int n = s.num_timesteps;
  const double soft_threshold = static_cast<double>(n) * (1.0 - static_cast<double>(o.soft));
  int64_t q_calls = 0;
  for (int step = 0; step < n; ++step) {
    const int t = n - 1 - step;
    const float w = GuidanceWeight(o, step, n, t, n);
    GuidedX0(d, noise, step, t, w, o.clip_x0);
    if (observer && !observer({step, n, t, w, x_.data(), x0_.data()}))
      return CancelledError("sampler: cancelled at DDPM step " + std::to_string(step));
    const float c1 = s.posterior_mean_coef1[static_cast<size_t>(t)];
    const float c2 = s.posterior_mean_coef2[static_cast<size_t>(t)];
    // nonzero_mask * exp(0.5 * log_variance): one scalar per row, then times the noise.
    const float scale = (t == 0 ? 0.0f : 1.0f) *
                        std::exp(0.5f * s.posterior_log_variance_clipped[static_cast<size_t>(t)]);
    random::FillNoise(noise, random::NoiseStream::kStep, step, size_, z_.data());
    for (int64_t i = 0; i < size_; ++i) x_[i] = (c1 * x0_[i] + c2 * x_[i]) + scale * z_[i];
    if (c != nullptr) {
      if (t > soft_threshold && t > 0) {
        const float sa = s.sqrt_alphas_cumprod[static_cast<size_t>(t - 1)];
        const float s1m = s.sqrt_one_minus_alphas_cumprod[static_cast<size_t>(t - 1)];
        random::FillNoise(noise, random::NoiseStream::kQSample, q_calls++, size_, q_.data());
        for (int32_t r : c->mask.soft_rows)
          for (int32_t dim : c->mask.dims) {
            const int64_t i = int64_t{r} * channels_ + dim;
            x_[i] = sa * c->value[static_cast<size_t>(i)] + s1m * q_[i];
          }
      }
      PasteRows(c->mask.hard_rows, c->mask.dims, c->value.data(), channels_, x_.data());
    }
  }
  std::copy(x_.begin(), x_.end(), out);
  return OkStatus();
}

}  // namespace lodge::diffusion
