#pragma once
// Every `s2d <command>` registers itself here; main.cc lists them in order.
#include <CLI/CLI.hpp>
#include <string>

#include <Eigen/Core>

#include "s2d/core/camera.h"
#include "s2d/core/metrics.h"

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

// --camera "fx,fy,cx,cy" -> camera with width/height 0 (taken from the images);
// throws s2d::Error naming the option. Defined in cmd_info.cc.
PinholeCamera ParseCamera(const std::string& text);
// --gt-camera-offset "x,y,z" (metres, in the ground truth's camera frame: where
// the tracked camera sits on the rig, OffsetCameraTrajectory); throws
// s2d::Error naming the option. Defined in cmd_info.cc.
Eigen::Vector3d ParseCameraOffset(const std::string& text);
// "Sim(3) scale per N ground-truth frames: ... -> scale drift X %" (s2d vo and
// s2d evaltraj); nothing with fewer than 2 windows. Defined in cmd_evaltraj.cc.
void PrintWindowScales(const TrajectoryErrors& errors);

}  // namespace s2d::app
