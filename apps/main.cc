// The `s2d` command: sub-commands as `colmap <command>`. The only place that
// knows the order vo -> densify -> mapping is cmd_densemap.cc.
#include <cstdio>
#include <exception>

#include "commands.h"
#include "s2d/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"s2d: sparse-to-dense depth and dense maps from monocular VO landmarks"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "s2d 0.1.0");
  s2d::app::AddDensemapCommand(app);
  s2d::app::AddVoCommand(app);
  s2d::app::AddDensifyCommand(app);
  s2d::app::AddTrainCommand(app);
  s2d::app::AddEvalCommand(app);
  s2d::app::AddEvalmapCommand(app);
  s2d::app::AddLidarCommand(app);
  s2d::app::AddSynthCommand(app);
  s2d::app::AddInfoCommand(app);
  s2d::app::AddEvalTrajCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "s2d: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
