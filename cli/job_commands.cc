// Placeholder: replaced by the issue that implements `lodge submit`.
#include "cli/command.h"

namespace lodge::cli {

void RegisterJobCommands(CLI::App& app) {
  auto* cmd = app.add_subcommand("submit", "(not built yet)");
  cmd->callback([] { Fail("submit", UnimplementedError("lodge submit is not built yet")); });
}

}  // namespace lodge::cli
