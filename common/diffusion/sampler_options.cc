#include "common/diffusion/sampler_options.h"

#include <cmath>

namespace lodge::diffusion {

StatusOr<SamplerKind> ParseSamplerKind(const std::string& text, const std::string& flag) {
  if (text == "ddim") return SamplerKind::kDdim;
  if (text == "ddpm") return SamplerKind::kDdpm;
  return InvalidArgumentError(flag + ": unknown sampler '" + text + "' (expected ddim|ddpm)");
}

const char* SamplerKindName(SamplerKind kind) {
  return kind == SamplerKind::kDdpm ? "ddpm" : "ddim";
}

Status ValidateSamplerOptions(const SamplerOptions& o) {
  if (o.kind == SamplerKind::kDdim && (o.steps < 1 || o.steps > 1000))
    return InvalidArgumentError("sampler steps: " + std::to_string(o.steps) + " outside [1, 1000]");
  if (!(o.soft >= 0.0f && o.soft <= 1.0f))
    return InvalidArgumentError("sampler soft: " + std::to_string(o.soft) + " outside [0, 1]");
  if (!std::isfinite(o.guidance_weight) || o.guidance_weight < 0.0f)
    return InvalidArgumentError("sampler guidance weight: must be finite and >= 0");
  if (!std::isfinite(o.eta) || o.eta < 0.0f)
    return InvalidArgumentError("sampler eta: must be finite and >= 0");
  return OkStatus();
}

}  // namespace lodge::diffusion
