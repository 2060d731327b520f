// Placeholder: `s2d synth` is not implemented yet (see the open issues).
#include "commands.h"
#include "s2d/core/error.h"

namespace s2d::app {
void AddSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("synth", "(not implemented yet)");
  cmd->callback([] { throw Error("s2d synth is not implemented yet"); });
}
}  // namespace s2d::app
