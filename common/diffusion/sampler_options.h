// Options of the LODGE samplers (spec ../shared/spec/lodge-inference.md §1.7, corrected by
// ../shared/golden/README.md "What running the official code showed"). Every default is the
// official value; its source is cited next to it. The CLI maps flags onto this struct and carries
// no defaults of its own.
//
// Thread safety: value type.
#ifndef LODGE_COMMON_DIFFUSION_SAMPLER_OPTIONS_H_
#define LODGE_COMMON_DIFFUSION_SAMPLER_OPTIONS_H_

#include <string>

#include "common/base/status.h"

namespace lodge::diffusion {

enum class SamplerKind : int {
  kDdim = 0,  // diffusion.py ddim_sample / inpaint_soft_ddim (infer_lodge.py setmode default)
  kDdpm = 1,  // diffusion.py inpaint_soft_loop (1000 ancestral p_sample steps)
};
StatusOr<SamplerKind> ParseSamplerKind(const std::string& text, const std::string& flag);
const char* SamplerKindName(SamplerKind kind);  // "ddim" | "ddpm"

// How the classifier-free guidance weight w varies over the steps; the guided output is
// unc + (cond - unc) * w (model.py guided_forward).
enum class GuidanceSchedule : int {
  kConstant = 0,  // w every step (global ddim_sample: self.guidance_weight)
  kRamp = 1,      // DDIM step k of K: min(linspace(0, 2w, K)[k], w) (inpaint_soft_ddim), k = 0 is
                  // w = 0, purely unconditional
  kDdpmClip =
      2,  // DDPM: w for t >= 0.1*1000, min(w, 1) below (p_mean_variance "guidance clipping")
};

struct SamplerOptions {
  SamplerKind kind = SamplerKind::kDdim;
  // DDIM: number of (t, t_next) pairs; timesteps = reversed(int(linspace(-1, 999, steps + 1)))
  // (ddim_sample: sampling_timesteps = 50). DDPM ignores it (always the schedule's 1000 steps).
  int steps = 50;
  float eta = 1.0f;              // ddim_sample: eta = 1
  float guidance_weight = 2.0f;  // GaussianDiffusion guidance_weight (configs: 2)
  GuidanceSchedule guidance =
      GuidanceSchedule::kRamp;  // local inpaint_soft_ddim; global: kConstant
  // Fraction of steps with soft-cue pasting (infer_lodge.py --soft; README command 1.0; argparse
  // default 0.0). DDIM: paste soft rows while t > 50*(1 - soft) in timestep units (official
  // quirk); DDPM: paste q_sample(value, i-1) while i > 1000*(1 - soft).
  float soft = 1.0f;
  bool clip_x0 = true;  // clip_denoised = True: x0 clamped to [-1, 1]
};

// InvalidArgument naming the option for steps < 1 (DDIM), soft outside [0, 1], non-finite values.
Status ValidateSamplerOptions(const SamplerOptions& options);

}  // namespace lodge::diffusion

#endif  // LODGE_COMMON_DIFFUSION_SAMPLER_OPTIONS_H_
