// Placeholder: replaced by the issue that implements `lodge generate`.
#include "cli/command.h"

namespace lodge::cli {

void RegisterGenerateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("generate", "(not built yet)");
  cmd->callback([] { Fail("generate", UnimplementedError("lodge generate is not built yet")); });
}

}  // namespace lodge::cli
