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

// The one flag -> options mapping of `lodge generate` and `lodge submit`: the options the
// flags describe (mode, generator, seed, genre: a name or an id below `num_genres`, local
// sampler, global steps: --steps sets both stages, DDPM takes no --steps, keyframes: the file
// read with "time" keys at `fps`); threads and on_progress stay at their defaults. The JobSpec
// is then transport::GenerateOptionsToJobSpec of it. InvalidArgument naming the flag.
StatusOr<pipeline::GenerateOptions> ResolveSampling(const SamplingFlags& f, int num_genres,
                                                    int fps);

}  // namespace lodge::cli

#endif  // LODGE_CLI_SAMPLING_FLAGS_H_
