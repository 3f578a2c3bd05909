#include "cli/sampling_flags.h"

#include "cli/flag_conventions.h"
#include "common/diffusion/sampler_options.h"
#include "common/pipeline/genre.h"
#include "common/random/noise.h"

namespace lodge::cli {

const char* const kKeyframesHelp = R"(Keyframes (--keyframes K.json) pin poses at chosen frames:
  {"keyframes": [{"frame": 0, "pose": "rest"},
                 {"time": 12.5, "pose": [139 numbers, the motion layout]},
                 {"frame": 900, "pose": "dance.npy:42"}]}
  "frame" counts at 30 fps, "time" is in seconds; "pose" is "rest", 139 numbers (contact 4 |
  root 3 | 22 joints x 6D) or row N of a (T,139) motion file. Root translation is never
  pinned; a keyframe outside the song is an error.)";

void AddSamplingFlags(CLI::App* cmd, SamplingFlags* f) {
  using diffusion::SamplerKind;
  const pipeline::GenerateOptions defaults;
  f->sampler = diffusion::SamplerKindName(defaults.local_sampler.kind);
  f->compat = pipeline::CompatModeName(defaults.mode);
  f->noise = random::NoiseGeneratorName(defaults.generator);
  cmd->add_option("--seed", f->seed, "noise seed")->capture_default_str()->group(kGroupSampling);
  cmd->add_option("--genre", f->genre, "dance genre, a name or an id")
      ->check(GenreValidator())
      ->default_str(std::to_string(defaults.genre))
      ->group(kGroupSampling);
  cmd->add_option("--sampler", f->sampler, "local-stage sampler")
      ->check(CLI::IsMember({diffusion::SamplerKindName(SamplerKind::kDdim),
                             diffusion::SamplerKindName(SamplerKind::kDdpm)}))
      ->capture_default_str()
      ->group(kGroupSampling);
  cmd->add_option("--steps", f->steps, "DDIM steps of both stages (ddim only; ddpm runs 1000)")
      ->check(CLI::Range(1, 1000))
      ->default_str(std::to_string(defaults.local_sampler.steps))
      ->group(kGroupSampling);
  cmd->add_option("--soft", f->soft, "soft-cue fraction of the steps")
      ->check(CLI::Range(0.0, 1.0))
      ->default_str(std::to_string(defaults.local_sampler.soft).substr(0, 3))
      ->group(kGroupSampling);
  cmd->add_option("--compat", f->compat,
                  "official: the released infer_lodge.py; improved: see the README")
      ->check(CLI::IsMember({pipeline::CompatModeName(pipeline::CompatMode::kImproved),
                             pipeline::CompatModeName(pipeline::CompatMode::kOfficial)}))
      ->capture_default_str()
      ->group(kGroupSampling);
  cmd->add_option("--noise", f->noise,
                  "noise generator (philox: Philox + Box-Muller; ctrnorm1: golden parity)")
      ->check(CLI::IsMember({random::NoiseGeneratorName(random::NoiseGenerator::kPhilox),
                             random::NoiseGeneratorName(random::NoiseGenerator::kCtrNorm1)}))
      ->capture_default_str()
      ->group(kGroupSampling);
  cmd->add_option("--keyframes", f->keyframes, "JSON file of poses to pin (format below)")
      ->check(CLI::ExistingFile)
      ->group(kGroupSampling);
}

StatusOr<pipeline::GenerateOptions> ResolveSampling(const SamplingFlags& f, int num_genres,
                                                    int fps) {
  pipeline::GenerateOptions o;
  LODGE_ASSIGN_OR_RETURN(o.mode, pipeline::ParseCompatMode(f.compat, "--compat"));
  LODGE_ASSIGN_OR_RETURN(o.generator, random::ParseNoiseGenerator(f.noise, "--noise"));
  o.seed = f.seed;
  if (!f.genre.empty()) {
    LODGE_ASSIGN_OR_RETURN(o.genre, pipeline::ParseGenre(f.genre, num_genres, "--genre"));
  }
  o.local_sampler = pipeline::DefaultLocalSamplerOptions();
  LODGE_ASSIGN_OR_RETURN(o.local_sampler.kind, diffusion::ParseSamplerKind(f.sampler, "--sampler"));
  if (o.local_sampler.kind == diffusion::SamplerKind::kDdpm) {
    o.local_sampler.guidance = diffusion::GuidanceSchedule::kDdpmClip;  // p_mean_variance
  }
  if (f.steps) {
    if (o.local_sampler.kind == diffusion::SamplerKind::kDdpm) {
      return InvalidArgumentError(
          "--steps applies to --sampler ddim only (DDPM runs the schedule's 1000 steps)");
    }
    o.local_sampler.steps = *f.steps;
    o.global_sampler.steps = *f.steps;  // both stages are DDIM with the same step count
  }
  if (f.soft) o.local_sampler.soft = *f.soft;
  LODGE_RETURN_IF_ERROR(
      diffusion::ValidateSamplerOptions(o.local_sampler).WithContext("--steps/--soft"));
  if (!f.keyframes.empty()) {
    LODGE_ASSIGN_OR_RETURN(o.keyframes, pipeline::LoadKeyframes(f.keyframes, fps));
  }
  return o;
}

}  // namespace lodge::cli
