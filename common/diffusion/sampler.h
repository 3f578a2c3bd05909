// The LODGE samplers (spec §1.7 as corrected by ../shared/golden/README.md), one window at a time:
//
// DDIM (diffusion.py ddim_sample / inpaint_soft_ddim): timesteps reversed(int(linspace(-1, T-1,
// K+1))) = 999, 979, ..., 19, -1 for K = 50. Per pair (t, t_next):
//   x0 = clamp(unc + (cond - unc) * w, -1, 1)
//   eps = (sqrt_recip_ac[t] * x - x0) / sqrt_recipm1_ac[t]
//   t_next < 0: return x0 (no pasting after the last step)
//   sigma = eta * sqrt((1 - a/a') (1 - a') / (1 - a)), c = sqrt(max(0, 1 - a' - sigma^2))
//   (the max is ours: float32 rounding makes the radicand slightly negative for step counts
//   other than 50, where torch would give NaN)
//   x = x0 * sqrt(a') + c * eps + sigma * z              (a = ac[t], a' = ac[t_next])
//   with a constraint: if t > 50 (1 - soft) paste the soft rows; always paste the hard rows.
// DDPM (inpaint_soft_loop / p_sample), i = T-1 .. 0:
//   w = guidance for t >= 0.1 T, min(w, 1) below; x0 = clamp(guided, -1, 1)
//   x = coef1[t] x0 + coef2[t] x + (t > 0) exp(0.5 logvar_clipped[t]) z   (z drawn at every i)
//   if i > T (1 - soft) and i > 0: soft rows = q_sample(value, i-1) = sqrt_ac[i-1] value +
//   sqrt_1m_ac[i-1] q; hard rows = value every step.
// Arithmetic is float32 in the official order of operations.
//
// Noise (common/random/noise.h): x_T = stream 0 call 0; step noise stream 1, call = step index;
// style noise stream 2, call 2k (uncond) and 2k+1 (cond) at step k; q_sample stream 3, call =
// index of the q_sample draw. Each call's row is the window's slice of the official batched
// draw, so a window sampled alone reproduces the batch.
//
// Buffers: a Sampler allocates its buffers once (constructor) and reuses them for every Run and
// step; one Sampler per thread.
//
// Thread safety: a Sampler is mutable per-request state; one thread at a time.
#ifndef LODGE_COMMON_DIFFUSION_SAMPLER_H_
#define LODGE_COMMON_DIFFUSION_SAMPLER_H_

#include <functional>
#include <vector>

#include "common/base/status.h"
#include "common/diffusion/constraint.h"
#include "common/diffusion/denoiser.h"
#include "common/diffusion/sampler_options.h"
#include "common/diffusion/schedule.h"
#include "common/random/noise.h"

namespace lodge::diffusion {

// The DDIM timestep list t_0 > t_1 > ... > t_K = -1 (K + 1 entries) as torch computes
// reversed(torch.linspace(-1, T - 1, K + 1).int()) in float32.
std::vector<int> DdimTimesteps(int steps, int num_timesteps);

// The guidance weight of step `step` (0-based) of `total_steps`, at timestep t.
float GuidanceWeight(const SamplerOptions& options, int step, int total_steps, int t,
                     int num_timesteps);

// Passed to the observer after each network evaluation pair.
struct StepInfo {
  int step = 0;                 // 0-based
  int total = 0;                // number of steps of this run
  int t = 0;                    // timestep of the network call
  float weight = 0;             // guidance weight used
  const float* x_in = nullptr;  // (frames, channels) the x fed to the network
  const float* x0 = nullptr;    // (frames, channels) clamped guided x0 prediction
};
// Returning false cancels the run (Run returns Cancelled).
using StepObserver = std::function<bool(const StepInfo&)>;

class Sampler {
 public:
  Sampler(int frames, int channels, int style_dim);

  // Samples one window into out (frames, channels). `constraint` may be null (global stage).
  // InvalidArgument for options or a constraint that do not fit; Cancelled if the observer said
  // so.
  Status Run(const DiffusionSchedule& schedule, Denoiser& denoiser, const SamplerOptions& options,
             const Constraint* constraint, const random::NoiseKey& noise, float* out,
             const StepObserver& observer = nullptr);

  // Number of network evaluation pairs Run performs with these options.
  static int NumSteps(const SamplerOptions& options, int num_timesteps);

 private:
  // x0 = clamp(unc + (cond - unc) * w); draws the two style noises of this step first.
  void GuidedX0(Denoiser& denoiser, const random::NoiseKey& noise, int step, int t, float w,
                bool clip);
  Status RunDdim(const DiffusionSchedule& s, Denoiser& d, const SamplerOptions& o,
                 const Constraint* c, const random::NoiseKey& noise, float* out,
                 const StepObserver& observer);
  Status RunDdpm(const DiffusionSchedule& s, Denoiser& d, const SamplerOptions& o,
                 const Constraint* c, const random::NoiseKey& noise, float* out,
                 const StepObserver& observer);

  int frames_, channels_, style_dim_;
  int64_t size_;
  std::vector<float> x_, x0_, unc_, cond_, z_, q_, style_;
};

}  // namespace lodge::diffusion

#endif  // LODGE_COMMON_DIFFUSION_SAMPLER_H_
