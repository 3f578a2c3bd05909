// Placeholder: replaced by the issue that implements `lodge export`.
#include "cli/command.h"

namespace lodge::cli {

void RegisterExportCommands(CLI::App& app) {
  auto* cmd = app.add_subcommand("export", "(not built yet)");
  cmd->callback([] { Fail("export", UnimplementedError("lodge export is not built yet")); });
}

}  // namespace lodge::cli
