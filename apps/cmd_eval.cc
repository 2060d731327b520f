// Placeholder: `s2d eval` is not implemented yet (see the open issues).
#include "commands.h"
#include "s2d/core/error.h"

namespace s2d::app {
void AddEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "(not implemented yet)");
  cmd->callback([] { throw Error("s2d eval is not implemented yet"); });
}
}  // namespace s2d::app
