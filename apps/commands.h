#pragma once
// Every `s2d <command>` registers itself here; main.cc lists them in order.
#include <CLI/CLI.hpp>

namespace s2d::app {

void AddInfoCommand(CLI::App& app);       // cmd_info.cc
void AddSynthCommand(CLI::App& app);      // cmd_synth.cc
void AddEvalTrajCommand(CLI::App& app);   // cmd_evaltraj.cc
void AddVoCommand(CLI::App& app);         // cmd_vo.cc
void AddTrainCommand(CLI::App& app);      // cmd_train.cc
void AddEvalCommand(CLI::App& app);       // cmd_eval.cc
void AddDensifyCommand(CLI::App& app);    // cmd_densify.cc
void AddDensemapCommand(CLI::App& app);   // cmd_densemap.cc
void AddEvalmapCommand(CLI::App& app);    // cmd_evalmap.cc
void AddLidarCommand(CLI::App& app);      // cmd_lidar.cc

}  // namespace s2d::app
