// The flag vocabulary shared by the three executables (`lodge`, lodge-coordinator,
// lodge-worker; issue #15): every time is a duration ("30s", "500ms", "2m",
// common/base/duration.h), an old spelling keeps working for one release with a one-line
// deprecation warning naming the new flag (or fails with a message naming it), and parse errors
// read "<program>: <what>" followed by where the flags are listed. The `lodge`-only parts (help
// groups, genres) are in cli/flag_conventions.h.
#ifndef LODGE_COMMON_FLAGS_FLAGS_H_
#define LODGE_COMMON_FLAGS_FLAGS_H_

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <string>

namespace lodge::flags {

// The longest time a daemon's time flag takes (heartbeat, reconnect delays, segment deadline,
// numerics wait). Far above any sensible setting, and a time point this far from now stays well
// inside steady_clock's int64 nanoseconds (~292 years).
inline constexpr std::chrono::milliseconds kMaxDaemonDuration = std::chrono::hours(24 * 30);

// "10s", "1500ms", "2m", "30d" (the shortest exact spelling; "0" for zero).
std::string FormatDuration(std::chrono::milliseconds d);

// A CLI11 transform that turns a duration (>= 0) into its milliseconds count, so that the option
// can be bound to an int64_t holding milliseconds. Use with ->type_name("DURATION").
CLI::Validator DurationMs();
// As DurationMs(), but the duration must be above zero and at most `max`: "0", "0.1ms" (which
// rounds to 0) and "31d" (with max 30d) are errors.
CLI::Validator PositiveDurationMs(std::chrono::milliseconds max = kMaxDaemonDuration);

// "lodge generate" for a subcommand of `lodge`, "lodge-worker" for a daemon: the names from the
// top-level app down, the top level's without its directory (CLI11 names it after argv[0]
// unless given a name).
std::string CommandPath(const CLI::App* cmd);

// Prints "<CommandPath(cmd)>: warning: <old_name> is deprecated; use <new_name>" on stderr.
void WarnDeprecated(const CLI::App* cmd, const std::string& old_name, const std::string& new_name);

// Hidden `old_name` that sets `*target` like `new_name` does and prints WarnDeprecated's line
// once.
template <typename T>
CLI::Option* AddDeprecatedAlias(CLI::App* cmd, const std::string& old_name,
                                const std::string& new_name, T* target);

// Hidden `old_name` taking a positive number in an old unit (`unit`: 1ms for "--heartbeat-ms",
// 1s for "--segment-deadline-s") that stores the same milliseconds into `*target_ms` as
// `new_name` (a DURATION flag bound to `*target_ms`) would, after WarnDeprecated's line. A value
// that is not a positive number, or that is above `max`, is an error naming `old_name`.
CLI::Option* AddDeprecatedUnitAlias(CLI::App* cmd, const std::string& old_name,
                                    const std::string& new_name, std::chrono::milliseconds unit,
                                    int64_t* target_ms,
                                    std::chrono::milliseconds max = kMaxDaemonDuration);

// A daemon's time flag: `name` as a DURATION (PositiveDurationMs) bound to `*target_ms`, whose
// current value is shown as the default, plus its old spelling `old_name`, a number in
// `old_unit` (AddDeprecatedUnitAlias). Returns the new option.
CLI::Option* AddDaemonDuration(CLI::App* app, const std::string& name,
                               const std::string& description, int64_t* target_ms,
                               const std::string& old_name, std::chrono::milliseconds old_unit);

// Hidden `old_name` (taking a value) whose use fails with a usage error "<old_name>: <message>".
CLI::Option* AddRemovedOption(CLI::App* cmd, const std::string& old_name,
                              const std::string& message);

// What a daemon's main does with a CLI11 parse exception: --help and --version print and give 0;
// any other error prints "<CommandPath(app)>: <what>" and "Run '<CommandPath(app)> --help' for the
// flags." on stderr and gives 2 (bad flags).
int ExitForParseError(CLI::App& app, const CLI::ParseError& e);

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

}  // namespace lodge::flags

#endif  // LODGE_COMMON_FLAGS_FLAGS_H_
