// Placeholder: replaced by the issue that implements `lodge convert`.
#include "cli/command.h"

namespace lodge::cli {

void RegisterConvertCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("convert", "(not built yet)");
  cmd->callback([] { Fail("convert", UnimplementedError("lodge convert is not built yet")); });
}

}  // namespace lodge::cli
