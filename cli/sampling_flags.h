// The flags that change the motion, shared by `lodge generate` and `lodge submit` (one name, one
// meaning, one validation): --seed, --genre <name|id>, --sampler ddim|ddpm, --steps K,
// --soft s, --compat improved|official, --noise philox|ctrnorm1, --keyframes K.json. All are in
// the Sampling help group with their allowed values and defaults; the defaults are the
// library's (pipeline::GenerateOptions, diffusion::SamplerOptions).
#ifndef LODGE_CLI_SAMPLING_FLAGS_H_
#define LODGE_CLI_SAMPLING_FLAGS_H_

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>

#include "common/base/status.h"
#include "common/pipeline/generate.h"

namespace lodge::cli {

struct SamplingFlags {
  uint64_t seed = 0;
  std::string genre;  // a name or an id; empty: 0
  std::string sampler;
  std::optional<int> steps;
  std::optional<float> soft;
  std::string compat;
  std::string noise;
  std::string keyframes;
};

// Adds the flags above to `cmd` (and sets their defaults in `f`).
void AddSamplingFlags(CLI::App* cmd, SamplingFlags* f);

// The keyframe file format, for a command's help footer.
extern const char* const kKeyframesHelp;

// Fills o->mode, generator, seed, local_sampler and global_sampler.steps (--steps sets both
// stages; DDPM takes no --steps). Genre and keyframes need the bundle: the caller resolves
// them. InvalidArgument naming the flag.
Status ResolveSampling(const SamplingFlags& f, pipeline::GenerateOptions* o);

}  // namespace lodge::cli

#endif  // LODGE_CLI_SAMPLING_FLAGS_H_
