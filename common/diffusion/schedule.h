// The diffusion schedule tables of one network, read from the bundle (spec §2.5, §0 fact 10):
// `<prefix>.diffusion.<buffer>`, prefix "global" or "local", each (num_timesteps,) float32 as the
// official GaussianDiffusion registered them (cosine schedule, s = 0.008, computed in float64
// and stored in float32). Loaded, never recomputed, so the samplers use the checkpoint's exact
// values.
//
// Buffers read: alphas_cumprod, sqrt_alphas_cumprod, sqrt_one_minus_alphas_cumprod,
// sqrt_recip_alphas_cumprod, sqrt_recipm1_alphas_cumprod, posterior_mean_coef1,
// posterior_mean_coef2, posterior_log_variance_clipped.
//
// Thread safety: immutable after construction; share freely.
#ifndef LODGE_COMMON_DIFFUSION_SCHEDULE_H_
#define LODGE_COMMON_DIFFUSION_SCHEDULE_H_

#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::diffusion {

// The official n_timestep (GaussianDiffusion default; configs leave it at 1000).
inline constexpr int kOfficialTimesteps = 1000;

struct DiffusionSchedule {
  int num_timesteps = 0;
  std::vector<float> alphas_cumprod;
  std::vector<float> sqrt_alphas_cumprod;
  std::vector<float> sqrt_one_minus_alphas_cumprod;
  std::vector<float> sqrt_recip_alphas_cumprod;
  std::vector<float> sqrt_recipm1_alphas_cumprod;
  std::vector<float> posterior_mean_coef1;
  std::vector<float> posterior_mean_coef2;
  std::vector<float> posterior_log_variance_clipped;

  // NotFound / InvalidArgument naming the tensor when a buffer is missing or of the wrong size;
  // DataLoss when alphas_cumprod is not in (0, 1] and non-increasing.
  static StatusOr<DiffusionSchedule> FromBundle(const bundle::Bundle& bundle,
                                                const std::string& prefix);
  // Checks sizes and alphas_cumprod as above; `what` names the source in errors.
  Status Validate(const std::string& what) const;
};

}  // namespace lodge::diffusion

#endif  // LODGE_COMMON_DIFFUSION_SCHEDULE_H_
