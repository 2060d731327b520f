// `s2d vo <sequence> [-o out/]`: monocular VO on any sequence reader's frames.
// Outputs (in -o):
//   trajectory.txt  TUM format (timestamp tx ty tz qx qy qz qw), tracked frames only
//   keyframes.txt   per keyframe its pose and landmarks (s2d/vo/keyframes_file.h)
//   landmarks.ply   ASCII PLY, one vertex (x y z, metres, world) per live landmark
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/metrics.h"
#include "s2d/core/progress.h"
#include "s2d/core/text.h"
#include "s2d/mapping/dense_map.h"
#include "s2d/vo/depth_scale.h"
#include "s2d/vo/keyframes_file.h"
#include "s2d/vo/visual_odometry.h"
#include "yaml_config.h"

namespace s2d::app {
namespace {

struct VoRun {
  VoStatistics stats;
  Trajectory estimate;
  Trajectory ground_truth;
  std::vector<Keyframe> keyframes;
  std::vector<Eigen::Vector3d> landmarks;
  std::string scale_source;
  double seconds = 0;
  double final_ba_ms = 0;  // final_global_ba, after the last frame (not in seconds)
  double fx = 0;           // the camera's, for the focal length check
  double focal_scale = 0;  // focal_length_check: EstimateFocalScale(), 0 = not run
  double focal_check_ms = 0;
};

VoRun RunVo(const RgbdSequence& sequence, const VoConfig& config, size_t max_frames,
            const std::string& label, bool trace = false) {
  VoRun run;
  const size_t n = max_frames > 0 ? std::min(max_frames, sequence.size()) : sequence.size();
  VisualOdometry vo(sequence.Camera(), config);
  ProgressBar progress(label, n);
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < n; ++i) {
    const RgbdFrame frame = sequence.Frame(i);
    cv::Mat metric;
    if (config.PassesDepthOf(i) && !frame.depth.empty()) {
      metric = frame.depth;  // the first frame's (the paper's scale protocol) or every frame's
    } else if (!frame.sparse_depth.empty()) {
      metric = frame.sparse_depth;
    }
    const TrackResult r = vo.Track(frame.rgb, frame.timestamp, metric);
    if (frame.world_from_cam) run.ground_truth.push_back({frame.timestamp, *frame.world_from_cam});
    if (trace) {
      const std::string loop =
          r.loop_closed ? " loop closed onto frame " + std::to_string(r.loop_onto_frame) : "";
      std::printf("frame %zu %s (%s) inliers %d features %d%s%s %.1f ms\n", i,
                  TrackStatusName(r.status), TrackMethodName(r.method), r.num_inliers,
                  r.num_features, r.is_keyframe ? " keyframe" : "", loop.c_str(), r.elapsed_ms);
    }
    if (i % 10 == 0 || i + 1 == n) {
      std::ostringstream extra;
      extra << TrackStatusName(r.status) << " inliers " << r.num_inliers;
      progress.Update(i + 1, extra.str());
    }
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (config.final_global_ba) run.final_ba_ms = vo.GlobalBundleAdjust();
  run.fx = sequence.Camera().fx();
  if (config.focal_length_check) {
    const auto t_check = std::chrono::steady_clock::now();
    run.focal_scale = vo.EstimateFocalScale();
    run.focal_check_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_check)
            .count();
  }
  run.estimate = vo.TrajectoryEstimate();
  progress.Finish();
  run.stats = vo.Statistics();
  run.keyframes = vo.Keyframes();
  run.landmarks = vo.Landmarks();
  run.scale_source = vo.ScaleSource();
  return run;
}

void WriteLandmarksPly(const std::string& path, const std::vector<Eigen::Vector3d>& points) {
  PointCloud cloud;
  for (const Eigen::Vector3d& p : points) cloud.points.push_back(p.cast<float>());
  PlyWriteOptions options;
  options.binary = false;
  WritePly(path, cloud, options);
}

double Percent(double part, double whole) { return whole > 0 ? 100 * part / whole : 0.0; }

// Frames with a pose from tracking: neither lost nor initialising.
double TrackedPercent(const VoStatistics& s) {
  return Percent(s.frames - s.lost - s.initializing, s.frames);
}

void PrintRun(const VoRun& run) {
  const VoStatistics& s = run.stats;
  std::printf(
      "frames %d: ok %d (%d repeated the previous image), lost %d, initializing %d, "
      "(re)initialisations %d, relocalisations %d (%d bridged); "
      "%d of the frames without a pose localised after (re)initialisation, %zu poses in the "
      "trajectory; tracked %.1f %%\n",
      s.frames, s.ok, s.repeated, s.lost, s.initializing, s.reinitializations, s.relocalizations,
      s.bridges, s.backfilled, run.estimate.size(), TrackedPercent(s));
  std::printf("keyframes %d, landmarks %d, loops closed %d, scale: %s, %.2f s (%.1f frames/s)\n",
              s.keyframes, s.landmarks, s.loop_closures, run.scale_source.c_str(), run.seconds,
              run.seconds > 0 ? s.frames / run.seconds : 0.0);

  std::printf(
      "median ms per frame: features %.2f, matching %.2f, pose %.2f, mapping %.2f, total %.2f "
      "(tracking: features + matching + pose %.2f); BA %.2f per keyframe\n",
      s.median.features_ms, s.median.matching_ms, s.median.pose_ms, s.median.mapping_ms,
      s.median_total_ms, s.median_tracking_ms, s.median.ba_ms);
  if (run.final_ba_ms > 0)
    std::printf("final global BA over every keyframe: %.0f ms (final_global_ba)\n",
                run.final_ba_ms);
  if (run.focal_scale > 0) {
    std::printf(
        "focal length check (the final BA with fx, fy free, not applied): the images prefer "
        "%.3f x the given fx %.1f = %.1f px, %.0f ms (focal_length_check)%s\n",
        run.focal_scale, run.fx, run.focal_scale * run.fx, run.focal_check_ms,
        std::abs(run.focal_scale - 1) > 0.03
            ? "; over 3 % off: try --camera with it (a run with the estimate moves further)"
            : "");
  }
}

void PrintErrors(const TrajectoryErrors& e) {
  std::printf(
      "ATE (Sim3) %.4f m = %.2f %% of the %.3f m path, ATE (SE3) %.4f m = %.2f %%, Sim3 scale "
      "%.4f, RPE(%d) %.4f m %.3f deg, %zu poses matched\n",
      e.ate_sim3_rmse, Percent(e.ate_sim3_rmse, e.gt_path_length), e.gt_path_length,
      e.ate_se3_rmse, Percent(e.ate_se3_rmse, e.gt_path_length), e.sim3_scale, e.rpe_delta,
      e.rpe_trans_rmse, e.rpe_rot_rmse_deg, e.matched_poses);
  PrintScaleDriftAndRotationGain(e);
}

// The map's scale against the sequence's measured depth (frame 0's depth is
// the map's own, so it is left out); nullopt when no keyframe has depth.
std::optional<MapDepthScale> DepthScaleOf(const VoRun& run, const RgbdSequence& sequence) {
  MapDepthScale d = MeasureMapDepthScale(run.keyframes, [&](int index) {
    return index > 0 ? sequence.Frame(static_cast<size_t>(index)).depth : cv::Mat();
  });
  if (d.keyframes.empty()) return std::nullopt;
  return d;
}

// With `trace`, also one line per keyframe: where a scale break starts.
void PrintDepthScale(const MapDepthScale& d, bool trace) {
  if (trace) {
    for (const KeyframeDepthScale& k : d.keyframes) {
      std::printf("keyframe at frame %d: map depth scale %.3f (%d samples)\n", k.frame_index,
                  k.ratio, k.samples);
    }
  }
  std::printf("map depth scale (measured / map depth at the landmarks, %zu keyframes) per %d frames:",
              d.keyframes.size(), d.window);
  for (double r : d.window_ratios) std::printf(" %.3f", r);
  std::printf(" -> spread %.2f %%\n", 100 * d.spread);
}

// `gt_camera_offset`: where the tracked camera sits in the ground truth's
// camera frame (zero: the same camera).
bool Evaluate(const VoRun& run, const Eigen::Vector3d& gt_camera_offset, TrajectoryErrors* e) {
  if (run.ground_truth.size() < 3 || run.estimate.size() < 3) return false;
  try {
    *e = EvaluateTrajectory(OffsetCameraTrajectory(run.ground_truth, gt_camera_offset),
                            run.estimate);
  } catch (const Error& err) {
    std::printf("trajectory evaluation skipped: %s\n", err.what());
    return false;
  }
  return true;
}

}  // namespace

void AddVoCommand(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("vo", "Monocular visual odometry: trajectory, keyframes, landmarks");
  // Reset on each registration: a process may parse more than one command line (tests).
  static std::string sequence_path, out_dir, config_path, format, camera, register_depth,
      gt_camera_offset;
  static int max_frames;
  static bool bench, trace;
  for (std::string* text : {&sequence_path, &out_dir, &config_path, &format, &camera,
                            &register_depth, &gt_camera_offset})
    text->clear();
  max_frames = 0;
  bench = false, trace = false;
  cmd->add_option("sequence", sequence_path,
                  "sequence folder (any reader: tum, frame, nyu, synthetic ...)")
      ->required();
  cmd->add_option("-o,--output", out_dir,
                  "output folder (trajectory.txt, keyframes.txt, landmarks.ply; groundtruth.txt "
                  "where the sequence has poses, for s2d evaltraj)");
  cmd->add_option("--config", config_path, "YAML config (see configs/vo.yaml)");
  cmd->add_option("--format", format, "force a sequence format instead of detecting it");
  cmd->add_option("--camera", camera,
                  "override the sequence's intrinsics: fx,fy,cx,cy (pixels), optionally "
                  "followed by OpenCV's distortion k1,k2,p1,p2[,k3]; e.g. when its file holds "
                  "another camera's");
  cmd->add_option("--register-depth", register_depth, kRegisterDepthHelp);
  cmd->add_option("--gt-camera-offset", gt_camera_offset,
                  "x,y,z (metres): where the tracked camera sits in the ground truth's camera "
                  "frame; the ATE and scale drift are measured against ground truth moved there "
                  "(e.g. 0.025,0,0 for a Kinect v1 whose poses are the depth camera's: its "
                  "colour camera sits about 2.5 cm along the depth camera's +x)");
  cmd->add_option("--max-frames", max_frames, "process at most N frames (0 = all)");
  cmd->add_flag("--trace", trace,
                "print one line per frame (status, how its pose was found, inliers, features, "
                "time) and the map depth scale per keyframe");
  cmd->add_flag(
      "--bench", bench,
      "benchmark: run with BA on the tracking thread and on its own thread, print a table");
  cmd->callback([] {
    VoConfig config;
    if (!config_path.empty()) LoadYamlConfig(config_path, config);
    config.Check();
    PrintEffectiveConfig("vo", config);
    const SequenceOptions options = ParseSequenceOptions(format, camera, register_depth);
    const Eigen::Vector3d offset =
        gt_camera_offset.empty() ? Eigen::Vector3d::Zero() : ParseCameraOffset(gt_camera_offset);
    const auto sequence = OpenSequence(sequence_path, options);
    std::printf("sequence %s (%s): %zu frames, camera %s\n", sequence->Name().c_str(),
                sequence->Format().c_str(), sequence->size(),
                sequence->Camera().ToString().c_str());
    if (!gt_camera_offset.empty())
      std::printf("ground truth moved to the tracked camera: offset %.4f %.4f %.4f m\n", offset.x(),
                  offset.y(), offset.z());
    std::fflush(stdout);
    // Created before the work, so that an unwritable -o fails at once.
    std::optional<RunOutputs> outputs;
    std::vector<std::string> files = {"trajectory.txt", "keyframes.txt", "landmarks.ply"};
    if (sequence->HasGroundTruthPoses()) files.push_back("groundtruth.txt");
    if (!out_dir.empty()) outputs.emplace(out_dir, files);
    const VoRun run = RunVo(*sequence, config, max_frames, "vo", trace);
    PrintRun(run);
    TrajectoryErrors e;
    const bool has_errors = Evaluate(run, offset, &e);
    if (has_errors) PrintErrors(e);
    const std::optional<MapDepthScale> depth_scale = DepthScaleOf(run, *sequence);
    if (depth_scale) PrintDepthScale(*depth_scale, trace);
    if (!out_dir.empty()) {
      // One unit (RunOutputs): never a trajectory of one run beside the landmarks of another.
      WriteTumTrajectory(outputs->Path("trajectory.txt"), run.estimate);
      WriteKeyframesFile(outputs->Path("keyframes.txt"), run.keyframes);
      WriteLandmarksPly(outputs->Path("landmarks.ply"), run.landmarks);
      // The sequence's own poses (no offset), with the frames' timestamps.
      if (sequence->HasGroundTruthPoses())
        WriteTumTrajectory(outputs->Path("groundtruth.txt"), run.ground_truth);
      outputs->Commit();
      std::printf("wrote %s/{%s}\n", out_dir.c_str(), Join(files, ", ").c_str());
    }
    if (bench) {
      VoConfig threaded = config;
      threaded.ba_thread = !config.ba_thread;
      const VoRun run2 = RunVo(*sequence, threaded, max_frames, "vo (bench)");
      TrajectoryErrors e2;
      const bool has_errors2 = Evaluate(run2, offset, &e2);
      const VoRun* runs[2] = {config.ba_thread ? &run2 : &run, config.ba_thread ? &run : &run2};
      const TrajectoryErrors* errs[2] = {config.ba_thread ? &e2 : &e, config.ba_thread ? &e : &e2};
      const bool has[2] = {config.ba_thread ? has_errors2 : has_errors,
                           config.ba_thread ? has_errors : has_errors2};
      std::printf(
          "\n| %s %dx%d | ORB ms | matching ms | pose ms | tracking ms | mapping ms | BA ms/KF "
          "| Track() ms | tracked %% | lost | segments | ATE Sim3 %% path | ATE SE3 %% path | scale "
          "error %% | scale drift %% | depth-scale spread %% |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
          sequence->Name().c_str(), sequence->Camera().width(), sequence->Camera().height());
      const std::optional<MapDepthScale> depth_scale2 = DepthScaleOf(run2, *sequence);
      const std::optional<MapDepthScale>* depth_scales[2] = {
          config.ba_thread ? &depth_scale2 : &depth_scale, config.ba_thread ? &depth_scale : &depth_scale2};
      for (int k = 0; k < 2; ++k) {
        const VoStatistics& s = runs[k]->stats;
        char ate[64] = "-", ate_se3[64] = "-", scale[64] = "-", drift[64] = "-", spread[64] = "-";
        // A spread needs two windows: "-" on sequences shorter than 200 frames.
        if (*depth_scales[k] && (*depth_scales[k])->window_ratios.size() >= 2)
          std::snprintf(spread, sizeof(spread), "%.2f", 100 * (*depth_scales[k])->spread);
        if (has[k]) {
          const TrajectoryErrors& er = *errs[k];
          std::snprintf(ate, sizeof(ate), "%.2f", Percent(er.ate_sim3_rmse, er.gt_path_length));
          std::snprintf(ate_se3, sizeof(ate_se3), "%.2f",
                        Percent(er.ate_se3_rmse, er.gt_path_length));
          std::snprintf(scale, sizeof(scale), "%.2f", 100 * std::abs(er.sim3_scale - 1));
          if (er.window_scales.size() >= 2)
            std::snprintf(drift, sizeof(drift), "%.2f", 100 * er.scale_drift);
        }
        std::printf(
            "| BA %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.1f | %d | %d | %s | %s | "
            "%s | %s | %s |\n",
            k == 0 ? "on tracking thread" : "on own thread", s.median.features_ms,
            s.median.matching_ms, s.median.pose_ms, s.median_tracking_ms, s.median.mapping_ms,
            s.median.ba_ms, s.median_total_ms, TrackedPercent(s), s.lost, s.reinitializations,
            ate, ate_se3, scale, drift, spread);
      }
      std::printf(
          "(medians over frames; tracking = ORB + matching + pose per frame; scale error = "
          "|Sim(3) scale - 1| against ground truth; scale drift = spread of the Sim(3) scales of "
          "100-frame windows; depth-scale spread = spread of the map's scale against the sequence's "
          "measured depth over 100-frame windows (RGB-D sequences); segments = map "
          "(re)initialisations, the first included)\n");
    }
  });
}

}  // namespace s2d::app
