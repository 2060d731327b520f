// Placeholder: `s2d densify` is not implemented yet (see the open issues).
#include "commands.h"
#include "s2d/core/error.h"

namespace s2d::app {
void AddDensifyCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("densify", "(not implemented yet)");
  cmd->callback([] { throw Error("s2d densify is not implemented yet"); });
}
}  // namespace s2d::app
