// Placeholder: `s2d densemap` is not implemented yet (see the open issues).
#include "commands.h"
#include "s2d/core/error.h"

namespace s2d::app {
void AddDensemapCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("densemap", "(not implemented yet)");
  cmd->callback([] { throw Error("s2d densemap is not implemented yet"); });
}
}  // namespace s2d::app
