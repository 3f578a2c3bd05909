// `lodge convert`: builds the model bundle.
//
//   lodge convert --global <epoch=2999.ckpt> --local <epoch=299.ckpt>
//                 --normalizer <Normalizer.pth> [--skeleton <smplx_neu_J_1.npy>] -o <out>
//   lodge convert --random --preset tiny|full [--seed N] -o <model>.safetensors
//
// The first form converts the official LODGE checkpoints (common/bundle/convert.h); the second
// writes an untrained bundle with random weights for development (common/bundle/random_bundle.h).
#include <cstdint>
#include <string>

#include "cli/command.h"
#include "common/base/logging.h"
#include "common/bundle/bundle.h"
#include "common/bundle/config.h"
#include "common/bundle/convert.h"
#include "common/bundle/random_bundle.h"

namespace lodge::cli {
namespace {

struct ConvertFlags {
  bundle::ConvertOptions convert;
  std::string output;
  bool random = false;
  std::string preset;
  uint64_t seed = 0;
};

Status RunConvert(const ConvertFlags& f) {
  if (f.output.empty()) return InvalidArgumentError("-o/--output is required");
  if (f.random) {
    if (!f.convert.global_checkpoint.empty() || !f.convert.local_checkpoint.empty() ||
        !f.convert.normalizer.empty() || !f.convert.skeleton.empty()) {
      return InvalidArgumentError(
          "--random cannot be combined with --global/--local/--normalizer/--skeleton");
    }
    if (f.preset.empty()) return InvalidArgumentError("--random needs --preset tiny|full");
    LODGE_ASSIGN_OR_RETURN(bundle::Preset preset, bundle::ParsePreset(f.preset));
    LODGE_RETURN_IF_ERROR(
        bundle::WriteRandomBundle(f.output, bundle::PresetConfig(preset), f.seed));
    GetLogger("cli")->warn("{}: wrote a RANDOM, UNTRAINED bundle (preset {}, seed {})", f.output,
                           f.preset, f.seed);
    return OkStatus();
  }
  if (!f.preset.empty()) return InvalidArgumentError("--preset only applies with --random");
  for (const auto& [flag, value] :
       {std::pair{"--global", &f.convert.global_checkpoint},
        std::pair{"--local", &f.convert.local_checkpoint},
        std::pair{"--normalizer", &f.convert.normalizer}}) {
    if (value->empty()) {
      return InvalidArgumentError(std::string(flag) + " is required (or use --random --preset)");
    }
  }
  LODGE_ASSIGN_OR_RETURN(bundle::ConvertReport report,
                         bundle::ConvertCheckpoints(f.convert, f.output));
  GetLogger("cli")->info("{}: wrote {} tensors (global {} / local {} network tensors)", f.output,
                         report.num_tensors, report.num_global, report.num_local);
  return OkStatus();
}

}  // namespace

void RegisterConvertCommand(CLI::App& app) {
  auto flags = std::make_shared<ConvertFlags>();
  auto* cmd = app.add_subcommand(
      "convert", "convert the official LODGE checkpoints (or random weights) into a model bundle");
  cmd->add_option("--global", flags->convert.global_checkpoint,
                  "global model checkpoint (epoch=2999.ckpt)");
  cmd->add_option("--local", flags->convert.local_checkpoint,
                  "local model checkpoint (epoch=299.ckpt)");
  cmd->add_option("--normalizer", flags->convert.normalizer, "Normalizer.pth");
  cmd->add_option("--skeleton", flags->convert.skeleton,
                  "rest joints smplx_neu_J_1.npy (55, 3); optional");
  cmd->add_option("-o,--output", flags->output, "output bundle (.safetensors)");
  cmd->add_flag("--random", flags->random, "write random, untrained weights instead");
  cmd->add_option("--preset", flags->preset, "with --random: tiny | full");
  cmd->add_option("--seed", flags->seed, "with --random: the weights' seed");
  cmd->callback([flags] {
    const Status status = RunConvert(*flags);
    if (!status.ok()) Fail("convert", status);
  });
}

}  // namespace lodge::cli
