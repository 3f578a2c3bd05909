// lodge: the user's CLI. `lodge --help` lists the subcommands.
#include <CLI/CLI.hpp>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "common/base/logging.h"

namespace lodge::cli {

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk:
      return kExitOk;
    case StatusCode::kInvalidArgument:
      return kExitUsage;
    case StatusCode::kCancelled:
      return kExitCancelled;
    case StatusCode::kUnavailable:
      return kExitUnavailable;
    default:
      return kExitFailure;
  }
}

void Fail(const std::string& command, const Status& status) {
  // People read the message; the status code name stays in the log (and in --json output).
  GetLogger("cli")->debug("lodge {}: {}", command, status.ToString());
  std::fprintf(stderr, "lodge %s: %s\n", command.c_str(), status.message().c_str());
  throw CLI::RuntimeError(ExitCodeFor(status));
}

}  // namespace lodge::cli

int main(int argc, char** argv) {
  CLI::App app{"lodge: long, full-body dance from any song with LODGE (CVPR 2024)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", LODGE_VERSION);
  // Global flags are accepted anywhere, also after a subcommand and its arguments (inherited by
  // every subcommand added below).
  app.fallthrough();
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "log verbosity")
      ->envname("LODGE_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  app.parse_complete_callback([&] {
    const lodge::LogLevel level = lodge::ParseLogLevel(log_level);
    lodge::InitLogging(level);
    // A short pattern on a user's terminal ("warning: ..."); the full one (time, logger,
    // thread) from --log-level debug on.
    if (level != lodge::LogLevel::kTrace && level != lodge::LogLevel::kDebug) {
      spdlog::set_pattern("%^%l%$: %v");
    }
  });

  lodge::cli::RegisterConvertCommand(app);
  lodge::cli::RegisterFeaturesCommand(app);
  lodge::cli::RegisterGenerateCommand(app);
  lodge::cli::RegisterExportCommands(app);
  lodge::cli::RegisterJobCommands(app);
  lodge::cli::RegisterEvalCommand(app);
  lodge::cli::RegisterBenchCommand(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // "lodge <cmd>: <what>", like the errors of the commands themselves.
    std::string cmd;
    for (const CLI::App* sub : app.get_subcommands()) cmd = " " + sub->get_name();
    std::fprintf(stderr, "lodge%s: %s\nRun 'lodge%s --help' for the flags.\n", cmd.c_str(),
                 e.what(), cmd.c_str());
    return lodge::cli::kExitUsage;
  }
  return 0;
}
