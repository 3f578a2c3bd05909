// The conventions every `lodge` subcommand follows, in one place (issue #15, after kubectl, ray
// and llama.cpp):
//   - flags are shown in named groups (kGroup*), subcommands in local / cluster groups;
//   - one name, one meaning: the song is positional where it is the main input and `--song`
//     where it is secondary; `-m/--model`, `-o/--output`, `--width/--height`, `--genre <name|id>`,
//     `--json` is always a switch, every timeout is a duration ("30s", "500ms", "2m");
//   - an old spelling keeps working for one release with a deprecation warning on stderr
//     (AddDeprecatedAlias) or, where its meaning changed, fails with a message naming the new
//     spelling (AddRemovedOption);
//   - allowed values are listed in the help and validated by CLI11 before any work starts.
#ifndef LODGE_CLI_FLAG_CONVENTIONS_H_
#define LODGE_CLI_FLAG_CONVENTIONS_H_

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::cli {

// Help groups of flags.
inline constexpr const char* kGroupInput = "Input";
inline constexpr const char* kGroupModel = "Model";
inline constexpr const char* kGroupSampling = "Sampling";
inline constexpr const char* kGroupAnalysis = "Analysis";  // lodge features
inline constexpr const char* kGroupOutputs = "Outputs";
inline constexpr const char* kGroupCluster = "Cluster";
// Help groups of subcommands (`lodge --help`).
inline constexpr const char* kCommandsLocal = "Local work (this machine)";
inline constexpr const char* kCommandsCluster = "Cluster work (a lodge-coordinator)";

// "30s", "500ms", "1.5s", "2m", "1h", "7d"; "0" alone means zero. A unit is required otherwise
// (common/base/duration.h).
// InvalidArgument naming `flag`.
StatusOr<std::chrono::milliseconds> ParseDuration(const std::string& text, const std::string& flag);
// "10s", "1500ms", "2m" (the shortest exact spelling).
std::string FormatDuration(std::chrono::milliseconds d);
// A CLI11 validator that turns a duration into its milliseconds count, so that the option can
// be bound to an int64_t holding milliseconds. Use with ->type_name("DURATION").
CLI::Validator DurationMs();

// The FineDance genre count (bundle local.num_genres of every released model); `lodge generate`
// checks the loaded bundle's own count again.
inline constexpr int kFineDanceGenres = 16;

// The genre names of the FineDance table, or an id in [0, 16): validated, kept as text.
CLI::Validator GenreValidator();

// Hidden `old_name` that sets `*target` like `new_name` does and prints
// "lodge <cmd>: warning: <old_name> is deprecated; use <new_name>" on stderr once.
template <typename T>
CLI::Option* AddDeprecatedAlias(CLI::App* cmd, const std::string& old_name,
                                const std::string& new_name, T* target);
// Hidden `old_name` (taking a value) whose use fails with a usage error "<old_name> <message>".
CLI::Option* AddRemovedOption(CLI::App* cmd, const std::string& old_name,
                              const std::string& message);

// --precision fp32|bf16 (nn::ops::Precision of the networks' GEMMs), in the Model group; shared
// by generate and bench (lodge-worker has its own flag set).
CLI::Option* AddPrecisionFlag(CLI::App* cmd, std::string* precision);

// Prints the deprecation warning (used by AddDeprecatedAlias).
void WarnDeprecated(const CLI::App* cmd, const std::string& old_name, const std::string& new_name);

template <typename T>
CLI::Option* AddDeprecatedAlias(CLI::App* cmd, const std::string& old_name,
                                const std::string& new_name, T* target) {
  CLI::Option* opt = cmd->add_option(old_name, *target, "deprecated: use " + new_name);
  opt->group("");  // hidden
  opt->check(CLI::Validator(
      [cmd, old_name, new_name](std::string&) {
        WarnDeprecated(cmd, old_name, new_name);
        return std::string();
      },
      ""));
  return opt;
}

}  // namespace lodge::cli

#endif  // LODGE_CLI_FLAG_CONVENTIONS_H_
