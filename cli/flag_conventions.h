// The conventions every `lodge` subcommand follows, in one place (issue #15, after kubectl, ray
// and llama.cpp):
//   - flags are shown in named groups (kGroup*), subcommands in local / cluster groups;
//   - one name, one meaning: the song is positional where it is the main input and `--song`
//     where it is secondary; `-m/--model`, `-o/--output`, `--width/--height`, `--genre <name|id>`,
//     `--json` is always a switch, every timeout is a duration ("30s", "500ms", "2m");
//   - an old spelling keeps working for one release with a deprecation warning on stderr
//     (AddDeprecatedAlias) or, where its meaning changed, fails with a message naming the new
//     spelling (AddRemovedOption); lodge-coordinator and lodge-worker follow the same rules
//     (common/flags/flags.h);
//   - allowed values are listed in the help and validated by CLI11 before any work starts.
#ifndef LODGE_CLI_FLAG_CONVENTIONS_H_
#define LODGE_CLI_FLAG_CONVENTIONS_H_

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/flags/flags.h"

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
// The shared part (common/flags/flags.h, also used by lodge-coordinator and lodge-worker):
// FormatDuration, DurationMs (a CLI11 transform to a milliseconds count; use with
// ->type_name("DURATION")), the deprecated / removed spellings.
using ::lodge::flags::AddDeprecatedAlias;
using ::lodge::flags::AddDeprecatedUnitAlias;
using ::lodge::flags::AddRemovedOption;
using ::lodge::flags::DurationMs;
using ::lodge::flags::FormatDuration;
using ::lodge::flags::WarnDeprecated;

// The FineDance genre count (bundle local.num_genres of every released model); `lodge generate`
// checks the loaded bundle's own count again.
inline constexpr int kFineDanceGenres = 16;

// The genre names of the FineDance table, or an id in [0, 16): validated, kept as text.
CLI::Validator GenreValidator();

// --precision fp32|bf16 (nn::ops::Precision of the networks' GEMMs), in the Model group; shared
// by generate and bench (lodge-worker has its own flag set).
CLI::Option* AddPrecisionFlag(CLI::App* cmd, std::string* precision);

}  // namespace lodge::cli

#endif  // LODGE_CLI_FLAG_CONVENTIONS_H_
