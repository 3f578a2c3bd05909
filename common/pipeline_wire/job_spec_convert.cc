#include "common/pipeline_wire/job_spec_convert.h"

#include <string>

#include "common/pipeline_wire/keyframe_convert.h"
#include "common/pipeline_wire/segment_convert.h"

namespace lodge::transport {

void GenerateOptionsToJobSpec(const pipeline::GenerateOptions& options, v1::JobSpec* spec) {
  spec->set_compat(pipeline::CompatModeName(options.mode));
  spec->set_noise(static_cast<v1::NoiseGenerator>(static_cast<int>(options.generator)));
  spec->set_seed(options.seed);
  spec->set_genre(options.genre);
  SamplerOptionsToProto(options.local_sampler, spec->mutable_sampler());
  spec->set_global_steps(options.global_sampler.steps);
  spec->clear_keyframes();
  for (const pipeline::Keyframe& k : options.keyframes) KeyframeToProto(k, spec->add_keyframes());
}

StatusOr<pipeline::GenerateOptions> GenerateOptionsFromJobSpec(const v1::JobSpec& spec,
                                                               int num_genres) {
  pipeline::GenerateOptions o;
  if (!spec.compat().empty()) {
    LODGE_ASSIGN_OR_RETURN(o.mode, pipeline::ParseCompatMode(spec.compat(), "job compat"));
  }
  if (!v1::NoiseGenerator_IsValid(spec.noise())) {
    return InvalidArgumentError("job noise generator " + std::to_string(spec.noise()) + " unknown");
  }
  o.generator = static_cast<random::NoiseGenerator>(static_cast<int>(spec.noise()));
  o.seed = spec.seed();
  o.genre = spec.genre();
  if (o.genre < 0 || o.genre >= num_genres) {
    return InvalidArgumentError("job genre " + std::to_string(o.genre) + " outside [0, " +
                                std::to_string(num_genres) + ")");
  }
  if (spec.has_sampler()) {
    LODGE_ASSIGN_OR_RETURN(o.local_sampler, SamplerOptionsFromProto(spec.sampler()));
  } else {
    o.local_sampler = pipeline::DefaultLocalSamplerOptions();
  }
  if (spec.global_steps() < 0) return InvalidArgumentError("job global_steps must be >= 0");
  if (spec.global_steps() > 0) o.global_sampler.steps = spec.global_steps();
  LODGE_ASSIGN_OR_RETURN(o.keyframes, KeyframesFromProto(spec.keyframes()));
  return o;
}

}  // namespace lodge::transport
