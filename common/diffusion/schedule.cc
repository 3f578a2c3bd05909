#include "common/diffusion/schedule.h"

#include <cmath>

namespace lodge::diffusion {

StatusOr<DiffusionSchedule> DiffusionSchedule::FromBundle(const bundle::Bundle& bundle,
                                                          const std::string& prefix) {
  const std::string base = prefix + ".diffusion.";
  LODGE_ASSIGN_OR_RETURN(const bundle::ConstTensor ac,
                         bundle.Tensor(base + "alphas_cumprod", {kOfficialTimesteps}));
  DiffusionSchedule s;
  s.num_timesteps = static_cast<int>(ac.num_elements());
  const std::pair<const char*, std::vector<float>*> tables[] = {
      {"alphas_cumprod", &s.alphas_cumprod},
      {"sqrt_alphas_cumprod", &s.sqrt_alphas_cumprod},
      {"sqrt_one_minus_alphas_cumprod", &s.sqrt_one_minus_alphas_cumprod},
      {"sqrt_recip_alphas_cumprod", &s.sqrt_recip_alphas_cumprod},
      {"sqrt_recipm1_alphas_cumprod", &s.sqrt_recipm1_alphas_cumprod},
      {"posterior_mean_coef1", &s.posterior_mean_coef1},
      {"posterior_mean_coef2", &s.posterior_mean_coef2},
      {"posterior_log_variance_clipped", &s.posterior_log_variance_clipped},
  };
  for (const auto& [name, dst] : tables) {
    LODGE_ASSIGN_OR_RETURN(const bundle::ConstTensor t,
                           bundle.Tensor(base + name, {static_cast<int64_t>(s.num_timesteps)}));
    dst->assign(t.data, t.data + t.num_elements());
  }
  LODGE_RETURN_IF_ERROR(s.Validate(bundle.path() + ": " + base + "*"));
  return s;
}

Status DiffusionSchedule::Validate(const std::string& what) const {
  const size_t n = static_cast<size_t>(num_timesteps);
  if (num_timesteps < 2)
    return InvalidArgumentError(what + ": schedule needs at least 2 timesteps");
  for (const auto* v :
       {&alphas_cumprod, &sqrt_alphas_cumprod, &sqrt_one_minus_alphas_cumprod,
        &sqrt_recip_alphas_cumprod, &sqrt_recipm1_alphas_cumprod, &posterior_mean_coef1,
        &posterior_mean_coef2, &posterior_log_variance_clipped}) {
    if (v->size() != n) return InvalidArgumentError(what + ": schedule tables differ in length");
    for (float x : *v)
      if (!std::isfinite(x)) return DataLossError(what + ": non-finite schedule value");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!(alphas_cumprod[i] > 0.0f && alphas_cumprod[i] <= 1.0f) ||
        (i > 0 && alphas_cumprod[i] > alphas_cumprod[i - 1]))
      return DataLossError(what + ": alphas_cumprod[" + std::to_string(i) +
                           "] is not in (0, 1] and non-increasing");
  }
  return OkStatus();
}

}  // namespace lodge::diffusion
