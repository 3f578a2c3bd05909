// `lodge convert`: builds the model bundle.
//
//   lodge convert --global <epoch=2999.ckpt> --local <epoch=299.ckpt>
//                 --normalizer <Normalizer.pth> [--skeleton <smplx_neu_J_1.npy>] -o <out>
//   lodge convert --random --preset tiny|full [--seed N] -o <model>.safetensors
//
// The first form converts the official LODGE checkpoints (common/convert/convert.h); the second
// writes an untrained bundle with random weights for development (common/convert/random_bundle.h).
#include <cstdint>
#include <filesystem>
#include <string>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/bundle/bundle.h"
#include "common/bundle/config.h"
#include "common/convert/convert.h"
#include "common/convert/random_bundle.h"

namespace lodge::cli {
namespace {

struct ConvertFlags {
  bundle::ConvertOptions convert;
  std::string output;
  bool random = false;
  std::string preset;
  uint64_t seed = 0;
  bool seed_given = false;
};

Status RunConvert(const ConvertFlags& f) {
  if (f.output.empty()) return InvalidArgumentError("-o/--output is required");
  const std::string dir = std::filesystem::path(f.output).parent_path().string();
  if (!dir.empty()) LODGE_RETURN_IF_ERROR(MakeDirectories(dir));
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
  if (!f.preset.empty() || f.seed_given) {
    return InvalidArgumentError("--preset and --seed only apply with --random");
  }
  for (const auto& [flag, value] : {std::pair{"--global", &f.convert.global_checkpoint},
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
  cmd->group(kCommandsLocal);
  constexpr const char* kCheckpoints = "Official checkpoints";
  constexpr const char* kRandom = "Random bundle (development)";
  cmd->add_option("--global", flags->convert.global_checkpoint,
                  "global model checkpoint (epoch=2999.ckpt)")
      ->group(kCheckpoints);
  cmd->add_option("--local", flags->convert.local_checkpoint,
                  "local model checkpoint (epoch=299.ckpt)")
      ->group(kCheckpoints);
  cmd->add_option("--normalizer", flags->convert.normalizer, "Normalizer.pth")->group(kCheckpoints);
  cmd->add_option("--skeleton", flags->convert.skeleton,
                  "rest joints smplx_neu_J_1.npy (55, 3); optional")
      ->group(kCheckpoints);
  cmd->add_flag("--random", flags->random, "write random, untrained weights instead")
      ->group(kRandom);
  cmd->add_option("--preset", flags->preset, "with --random: the network sizes")
      ->check(CLI::IsMember({"tiny", "full"}))
      ->group(kRandom);
  auto* seed = cmd->add_option("--seed", flags->seed, "with --random: the weights' seed")
                   ->capture_default_str()
                   ->group(kRandom);
  cmd->add_option("-o,--output", flags->output, "output bundle (.safetensors)")
      ->required()
      ->group(kGroupOutputs);
  cmd->callback([flags, seed] {
    flags->seed_given = seed->count() > 0;
    const Status status = RunConvert(*flags);
    if (!status.ok()) Fail("convert", status);
  });
}

}  // namespace lodge::cli
