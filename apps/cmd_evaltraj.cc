// `s2d evaltraj gt.txt est.txt`: ATE after Sim(3) and SE(3) Umeyama alignment
// and RPE over a frame delta, TUM trajectories in, association as TUM's tools;
// the scale of each 100-frame window and their spread (scale drift).
#include <cstdio>
#include <string>

#include "commands.h"
#include "s2d/core/error.h"
#include "s2d/core/metrics.h"
#include "s2d/core/pose.h"
#include "yaml_config.h"

namespace s2d::app {
namespace {

struct EvalTrajRun {
  std::string groundtruth, estimate;
  int delta = 1;
  double max_dt = 0.02;  // s
  std::string gt_camera_offset;  // "x,y,z" metres; empty = none

  template <class V>
  void VisitFields(V& v) {
    v("groundtruth", groundtruth);
    v("estimate", estimate);
    v("delta", delta);
    v("max_dt", max_dt);
    v("gt_camera_offset", gt_camera_offset);
  }
};

}  // namespace

void AddEvalTrajCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "evaltraj",
      "Compare an estimated trajectory with ground truth (TUM format 'timestamp tx ty tz qx "
      "qy qz qw'): ATE after Sim(3) and SE(3) alignment, RPE");
  // Reset on each registration: a process may parse more than one command line (tests).
  static std::string gt_path, est_path, gt_camera_offset;
  static int delta;
  static double max_dt;
  gt_path.clear(), est_path.clear(), gt_camera_offset.clear();
  delta = 1, max_dt = 0.02;
  cmd->add_option("groundtruth", gt_path, "ground-truth trajectory (TUM format)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("estimate", est_path, "estimated trajectory (TUM format)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--delta", delta, "RPE frame delta (matched poses)")->check(CLI::PositiveNumber);
  cmd->add_option("--max-dt", max_dt, "timestamp association window, s")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gt-camera-offset", gt_camera_offset,
                  "x,y,z (metres): the estimate's camera sits there in the ground truth's camera "
                  "frame, so ground-truth positions move by R * offset first; e.g. 0.025,0,0 "
                  "for a Kinect v1 whose ground truth is the depth camera's (its colour camera "
                  "sits about 2.5 cm along the depth camera's +x)");
  cmd->callback([] {
    PrintEffectiveConfig("evaltraj",
                         EvalTrajRun{gt_path, est_path, delta, max_dt, gt_camera_offset});
    Trajectory gt = ReadTumTrajectory(gt_path);
    if (!gt_camera_offset.empty())
      gt = OffsetCameraTrajectory(gt, ParseCameraOffset(gt_camera_offset));
    const Trajectory est = ReadTumTrajectory(est_path);
    const TrajectoryErrors e = EvaluateTrajectory(gt, est, delta, max_dt);
    std::printf("ground truth:    %s (%zu poses)\n", gt_path.c_str(), gt.size());
    std::printf("estimate:        %s (%zu poses)\n", est_path.c_str(), est.size());
    std::printf("matched poses:   %zu (within %.3f s)\n", e.matched_poses, max_dt);
    std::printf("gt path length:  %.4f m\n", e.gt_path_length);
    std::printf("ATE Sim(3):      %.4f m RMSE (scale est->gt %.4f)\n", e.ate_sim3_rmse,
                e.sim3_scale);
    std::printf("ATE SE(3):       %.4f m RMSE\n", e.ate_se3_rmse);
    std::printf("RPE (delta %d):   %.4f m, %.3f deg RMSE (estimate scaled by the Sim(3) scale)\n",
                e.rpe_delta, e.rpe_trans_rmse, e.rpe_rot_rmse_deg);
    if (e.gt_path_length > 0) {
      std::printf("ATE Sim(3) / path length: %.2f %%\n", 100 * e.ate_sim3_rmse / e.gt_path_length);
    }
    PrintScaleDriftAndRotationGain(e);
  });
}

void PrintScaleDriftAndRotationGain(const TrajectoryErrors& e) {
  if (e.window_scales.size() >= 2) {
    std::printf("Sim(3) scale per %d ground-truth frames:", e.scale_window);
    for (double scale : e.window_scales) std::printf(" %.3f", scale);
    std::printf(" -> scale drift %.2f %%\n", 100 * e.scale_drift);
  }
  if (e.rotation_gain_all > 0) {
    // A focal length off by a factor k scales the turns about x and y by 1/k.
    const double x = e.rotation_gain.x(), y = e.rotation_gain.y();
    const char* hint = x < 0.95 && y < 0.95   ? " (under 1 about x and y: focal length too long?)"
                       : x > 1.05 && y > 1.05 ? " (over 1 about x and y: focal length too short?)"
                                              : "";
    std::printf(
        "rotation gain (estimate / ground truth, rotations over %d poses): %.3f; x %.3f, y %.3f, "
        "roll %.3f%s\n",
        e.rotation_delta, e.rotation_gain_all, x, y, e.rotation_gain.z(), hint);
  }
}

}  // namespace s2d::app
