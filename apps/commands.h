#pragma once
// Every `s2d <command>` registers itself here; main.cc lists them in order.
#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <string>

#include "s2d/core/camera.h"
#include "s2d/core/dataset.h"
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

// ParseCamera and ParseDepthRegistration (s2d/core/dataset.h) read --camera and
// --register-depth.
inline constexpr const char* kCameraHelp =
    "override the sequence's intrinsics: fx,fy,cx,cy[,k1,k2,p1,p2[,k3]] (OpenCV's distortion); "
    "with --register-depth, the colour camera's";
inline constexpr const char* kRegisterDepthHelp =
    "fx,fy,cx,cy,x,y,z: the depth images are a camera of their own, not registered to the "
    "colour images (e.g. 7-Scenes): its intrinsics, and where the colour camera sits in its "
    "frame (metres); each frame's depth is projected into the colour camera (--camera, else "
    "the sequence's) and ground-truth poses move to it. scripts/rgbd_edge_alignment.py "
    "estimates both";
// --fusion of densemap and evalmap (DensemapConfig's mapping.fusion).
inline constexpr const char* kFusionHelp =
    "mapping.fusion: 'points' (per-voxel average of the points; with mapping.mesh, the "
    "default, also mesh.ply from a TSDF beside it) or 'tsdf' (signed distance "
    "fusion, multi-view check: the map is the mesh's vertices)";
// SequenceOptions from the options above ("" = not given).
SequenceOptions ParseSequenceOptions(const std::string& format, const std::string& camera,
                                     const std::string& register_depth);
// --gt-camera-offset "x,y,z" (metres, in the ground truth's camera frame: where
// the tracked camera sits on the rig, OffsetCameraTrajectory); throws
// s2d::Error naming the option. Defined in cmd_info.cc.
Eigen::Vector3d ParseCameraOffset(const std::string& text);
// "Sim(3) scale per N ground-truth frames: ... -> scale drift X %" (nothing
// with fewer than 2 windows) and "rotation gain ..." (s2d vo and s2d
// evaltraj). Defined in cmd_evaltraj.cc.
void PrintScaleDriftAndRotationGain(const TrajectoryErrors& errors);

}  // namespace s2d::app
