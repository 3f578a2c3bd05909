// The `lodge` command-line tool: one subcommand family per file, registered from main.cc.
//
// Each Register*() adds its subcommand(s) to the app. A subcommand's callback does its work
// and, on failure, calls Fail(), which prints "lodge <cmd>: <status>" to stderr and makes the
// process exit with ExitCodeFor(status). Flags map onto the library's options structs; the
// CLI never carries defaults of its own.
#ifndef LODGE_CLI_COMMAND_H_
#define LODGE_CLI_COMMAND_H_

#include <CLI/CLI.hpp>
#include <string>

#include "common/base/status.h"

namespace lodge::cli {

// Exit codes a script can rely on.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;      // the operation failed (see stderr)
inline constexpr int kExitUsage = 2;        // bad flags or arguments
inline constexpr int kExitCancelled = 3;    // `lodge wait`: the job was cancelled
inline constexpr int kExitUnavailable = 4;  // the coordinator could not be reached

int ExitCodeFor(const Status& status);

// Prints the error and throws CLI::RuntimeError(ExitCodeFor(status)), which main() turns into
// the process exit code. REQUIRES: !status.ok().
[[noreturn]] void Fail(const std::string& command, const Status& status);

void RegisterConvertCommand(CLI::App& app);   // lodge convert
void RegisterFeaturesCommand(CLI::App& app);  // lodge features
void RegisterGenerateCommand(CLI::App& app);  // lodge generate
void RegisterExportCommands(CLI::App& app);   // lodge export, lodge render
void RegisterJobCommands(CLI::App& app);  // lodge submit/status/list/workers/cancel/wait/get/keygen
void RegisterEvalCommand(CLI::App& app);  // lodge eval (eval_command.cc)
void RegisterBenchCommand(CLI::App& app);  // lodge bench

}  // namespace lodge::cli

#endif  // LODGE_CLI_COMMAND_H_
