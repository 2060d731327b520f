// `s2d evalmap`: map accuracy and completeness per densify backend, side by side.
#include <cstdio>

#include "commands.h"
#include "densemap_pipeline.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "yaml_config.h"

namespace s2d::app {

void AddEvalmapCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "evalmap",
      "Compare dense maps of densify backends against the ground-truth map (GT depth + poses); VO "
      "runs once and every backend densifies the same keyframes");
  // Reset on each registration: a process may parse more than one command line (tests).
  static std::string sequence, out_dir, config_path, model, poses, landmarks, camera,
      register_depth, fusion;
  static bool causes;
  static std::vector<std::string> backends;
  static int max_frames;
  static double landmark_noise, landmark_outliers;
  static std::vector<double> min_confidences;
  for (std::string* text :
       {&sequence, &config_path, &model, &poses, &landmarks, &camera, &register_depth, &fusion})
    text->clear();
  out_dir = "out_evalmap";
  causes = false;
  backends = {"gt", "cnn", "delaunay", "nearest", "ipbasic", "bilateral"};
  max_frames = 0;
  landmark_noise = 0, landmark_outliers = 0;
  min_confidences.clear();
  cmd->add_option("sequence", sequence,
                  "sequence with GT depth and poses; none = the default synthetic sequence");
  cmd->add_option("-o,--output", out_dir, "output folder (one sub-folder per backend)")
      ->capture_default_str();
  cmd->add_option("--config", config_path, "YAML config (see configs/densemap.yaml)");
  cmd->add_option("--backends", backends, "backends to compare")->delimiter(',')->capture_default_str();
  cmd->add_option("--model", model, "model file for the cnn backend");
  cmd->add_option("--max-frames", max_frames, "use only the first N frames");
  cmd->add_option("--camera", camera, kCameraHelp);
  cmd->add_option("--register-depth", register_depth, kRegisterDepthHelp);
  cmd->add_option("--fusion", fusion, kFusionHelp);
  cmd->add_option("--poses", poses,
                  "stitch with 'vo' (default) or 'gt' poses (VO still picks the keyframes and "
                  "gives the landmarks)");
  cmd->add_option("--landmarks", landmarks,
                  "sparse depth from 'vo' landmarks (default) or 'gt': ground-truth depth at the "
                  "VO's landmark pixels (same pixels, true depth)");
  cmd->add_option("--landmark-noise", landmark_noise,
                  "with --landmarks gt or --causes: each ground-truth sample times 1 + N(0, sigma) "
                  "(landmark_noise)");
  cmd->add_option("--landmark-outliers", landmark_outliers,
                  "with --landmarks gt or --causes: this share of the ground-truth samples 10-40 % "
                  "nearer or farther (landmark_outliers)");
  cmd->add_flag("--causes", causes,
                "separate the causes of map error: run VO poses + VO landmarks, GT poses + VO "
                "landmarks and GT poses + GT landmark depth on the same keyframes (overrides "
                "--poses and --landmarks)");
  cmd->add_option("--min-confidence", min_confidences,
                  "run every setting once per densify.min_confidence in this list (e.g. "
                  "0,0.25,0.5,0.7): the report's tables get a row per value and "
                  "confidence_curve.png draws accuracy against completeness")
      ->delimiter(',');
  cmd->callback([] {
    DensemapConfig config;
    if (!config_path.empty()) LoadYamlConfig(config_path, config);
    if (!model.empty()) config.model_path = model;
    if (max_frames > 0) config.max_frames = max_frames;
    if (!camera.empty()) config.camera = camera;
    if (!register_depth.empty()) config.register_depth = register_depth;
    if (!fusion.empty()) config.mapping.fusion = fusion;
    if (!poses.empty()) config.pose_source = poses;
    if (!landmarks.empty()) config.landmark_depth = landmarks;
    if (landmark_noise > 0) config.landmark_noise = landmark_noise;
    if (landmark_outliers > 0) config.landmark_outliers = landmark_outliers;
    config.evaluate = true;
    config.Check();
    config.CheckPerturbationApplies(causes);
    PrintEffectiveConfig("evalmap", config);
    std::fflush(stdout);
    std::string path = sequence;
    if (path.empty()) path = EnsureDefaultSequence(JoinPath(out_dir, "synthetic_sequence"), config);
    std::vector<EvalmapSetting> settings =
        causes ? CauseSeparationSettings() : std::vector<EvalmapSetting>{};
    if (!min_confidences.empty() && settings.empty())
      settings = {{config.poses(), config.landmarks()}};
    const EvalmapResult r = RunEvalmap(path, out_dir, config, backends, true,
                                       WithMinConfidences(settings, min_confidences));
    std::printf("%s\nreport: %s\n", FormatEvalmapReport(r, config).c_str(), r.report_path.c_str());
    if (!r.curve_path.empty()) std::printf("confidence curve: %s\n", r.curve_path.c_str());
    if (r.backends.empty()) throw Error("evalmap: every backend failed (see " + r.report_path + ")");
  });
}

}  // namespace s2d::app
