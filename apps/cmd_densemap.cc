// `s2d densemap`: VO -> sparse depth -> densify -> dense map (the main job).
#include <cstdio>

#include "commands.h"
#include "densemap_pipeline.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "yaml_config.h"

namespace s2d::app {

namespace {
std::string BackendHelp() {
  std::string s = "densifier: gt (ground-truth depth, the ideal)";
  for (const std::string& b : DepthPredictor::AvailableBackends()) s += ", " + b;
  return s;
}
}  // namespace

void AddDensemapCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "densemap",
      "Dense 3D map from monocular VO landmarks densified by the CNN (no sequence: the built-in "
      "synthetic demo)");
  // Reset on each registration: a process may parse more than one command line (tests).
  static std::string sequence, out_dir, config_path, backend, model, poses, camera, register_depth,
      fusion;
  static int max_frames;
  static bool no_eval, ascii;
  for (std::string* text :
       {&sequence, &config_path, &backend, &model, &poses, &camera, &register_depth, &fusion})
    text->clear();
  out_dir = "out";
  max_frames = 0;
  no_eval = false, ascii = false;
  cmd->add_option("sequence", sequence,
                  "sequence folder (TUM, frame-%06d, NYU raw / HDF5 scene, synthetic, ...); "
                  "none = render the default synthetic sequence into <out>/synthetic_sequence");
  cmd->add_option("-o,--output", out_dir, "output folder")->capture_default_str();
  cmd->add_option("--config", config_path, "YAML config (see configs/densemap.yaml)");
  cmd->add_option("--backend", backend, BackendHelp());
  cmd->add_option("--model", model, "model file for --backend cnn / torchscript");
  cmd->add_option("--max-frames", max_frames, "use only the first N frames");
  cmd->add_option("--camera", camera, kCameraHelp);
  cmd->add_option("--register-depth", register_depth, kRegisterDepthHelp);
  cmd->add_option("--fusion", fusion, kFusionHelp);
  cmd->add_option("--poses", poses, "stitch with 'vo' (default) or 'gt' poses");
  cmd->add_flag("--no-eval", no_eval, "skip the ground-truth evaluation");
  cmd->add_flag("--ascii", ascii, "write map.ply as ASCII (default: binary little-endian)");
  cmd->callback([] {
    DensemapConfig config;
    if (!config_path.empty()) LoadYamlConfig(config_path, config);
    if (!backend.empty()) config.backend = backend;
    if (!model.empty()) config.model_path = model;
    if (max_frames > 0) config.max_frames = max_frames;
    if (!camera.empty()) config.camera = camera;
    if (!register_depth.empty()) config.register_depth = register_depth;
    if (!fusion.empty()) config.mapping.fusion = fusion;
    if (!poses.empty()) config.pose_source = poses;
    if (no_eval) config.evaluate = false;
    if (ascii) config.ply_ascii = true;
    config.Check();
    config.CheckPerturbationApplies(false);
    PrintEffectiveConfig("densemap", config);
    std::fflush(stdout);
    std::string path = sequence;
    if (path.empty()) {
      // Fail before rendering when the shipped model is missing.
      if (config.backend == "cnn" && !FileExists(ResolveModelPath(config.model_path))) {
        throw Error(config.model_path +
                    ": the shipped CNN model is missing (looked in the current folder and in " +
                    std::string(S2D_SOURCE_DIR) +
                    "); train it with `s2d train`, or run with --backend delaunay");
      }
      path = EnsureDefaultSequence(JoinPath(out_dir, "synthetic_sequence"), config);
    }
    const DensemapResult r = RunDensemap(path, out_dir, config);
    std::printf("\n%s\n", FormatReport(r, config).c_str());
    std::printf("map:    %s (%zu points)\nreport: %s\nviews:  %s\n", r.map_path.c_str(),
                r.map_points, r.report_path.c_str(), r.views_path.c_str());
  });
}

}  // namespace s2d::app
