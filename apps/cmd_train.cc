// Placeholder: `s2d train` is not implemented yet (see the open issues).
#include "commands.h"
#include "s2d/core/error.h"

namespace s2d::app {
void AddTrainCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("train", "(not implemented yet)");
  cmd->callback([] { throw Error("s2d train is not implemented yet"); });
}
}  // namespace s2d::app
