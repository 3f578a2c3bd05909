// lodge: the user's CLI. `lodge --help` lists the subcommands.
#include <CLI/CLI.hpp>

#include "cli/command.h"
#include "common/base/logging.h"

namespace lodge::cli {

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk: return kExitOk;
    case StatusCode::kInvalidArgument: return kExitUsage;
    case StatusCode::kCancelled: return kExitCancelled;
    case StatusCode::kUnavailable: return kExitUnavailable;
    default: return kExitFailure;
  }
}

void Fail(const std::string& command, const Status& status) {
  std::fprintf(stderr, "lodge %s: %s\n", command.c_str(), status.ToString().c_str());
  throw CLI::RuntimeError(ExitCodeFor(status));
}

}  // namespace lodge::cli

int main(int argc, char** argv) {
  CLI::App app{"lodge: long, full-body dance from any song with LODGE (CVPR 2024)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", LODGE_VERSION);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")
      ->envname("LODGE_LOG_LEVEL")
      ->capture_default_str();
  app.parse_complete_callback([&] { lodge::InitLogging(lodge::ParseLogLevel(log_level)); });

  lodge::cli::RegisterConvertCommand(app);
  lodge::cli::RegisterFeaturesCommand(app);
  lodge::cli::RegisterGenerateCommand(app);
  lodge::cli::RegisterExportCommands(app);
  lodge::cli::RegisterJobCommands(app);
  lodge::cli::RegisterBenchCommand(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : lodge::cli::kExitUsage;
  }
  return 0;
}
