// Placeholder: replaced by the issue that implements `lodge features`.
#include "cli/command.h"

namespace lodge::cli {

void RegisterFeaturesCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("features", "(not built yet)");
  cmd->callback([] { Fail("features", UnimplementedError("lodge features is not built yet")); });
}

}  // namespace lodge::cli
