// `s2d evalmap`: map accuracy and completeness per densify backend, side by side.
#include <cstdio>
#include <sstream>

#include "commands.h"
#include "densemap_pipeline.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "yaml_config.h"

namespace s2d::app {

void AddEvalmapCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "evalmap",
      "Compare dense maps of densify backends against the ground-truth map (GT depth + poses)");
  static std::string sequence, out_dir = "out_evalmap", config_path, model, poses;
  static std::vector<std::string> backends = {"gt", "cnn", "delaunay", "nearest", "ipbasic",
                                              "bilateral"};
  static int max_frames = 0;
  cmd->add_option("sequence", sequence,
                  "sequence with GT depth and poses; none = the default synthetic sequence");
  cmd->add_option("-o,--output", out_dir, "output folder (one sub-folder per backend)")
      ->capture_default_str();
  cmd->add_option("--config", config_path, "YAML config (see configs/densemap.yaml)");
  cmd->add_option("--backends", backends, "backends to compare")->delimiter(',')->capture_default_str();
  cmd->add_option("--model", model, "model file for the cnn backend");
  cmd->add_option("--max-frames", max_frames, "use only the first N frames");
  cmd->add_option("--poses", poses, "stitch with 'vo' (default) or 'gt' poses");
  cmd->callback([] {
    DensemapConfig config;
    if (!config_path.empty()) LoadYamlConfig(config_path, config);
    if (!model.empty()) config.model_path = model;
    if (max_frames > 0) config.max_frames = max_frames;
    if (!poses.empty()) config.pose_source = poses;
    config.evaluate = true;
    config.Check();
    std::string path = sequence;
    if (path.empty()) path = EnsureDefaultSequence(JoinPath(out_dir, "synthetic_sequence"), config);
    std::ostringstream table;
    table << "| backend | keyframes densified | map points | accuracy median (m) | mean (m) | "
             "p90 (m) | completeness (<= "
          << config.completeness_threshold_m
          << " m) | depth MAE in trusted region (m) | densify ms/keyframe | ATE Sim(3) (m) |\n"
             "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const std::string& backend : backends) {
      DensemapConfig c = config;
      c.backend = backend;
      c.Check();
      std::fprintf(stderr, "[evalmap] backend %s\n", backend.c_str());
      DensemapResult r;
      try {
        r = RunDensemap(path, JoinPath(out_dir, backend), c);
      } catch (const Error& e) {
        std::fprintf(stderr, "[evalmap] %s: %s\n", backend.c_str(), e.what());
        table << "| " << backend << " | failed: " << e.what() << " |||||||||\n";
        continue;
      }
      if (!r.has_map_accuracy) throw Error(path + ": no ground truth to evaluate the map against");
      double densify_ms = 0;
      for (const StageTime& s : r.stages)
        if (s.name == "densify" && s.calls) densify_ms = s.total_ms / s.calls;
      char line[512];
      std::snprintf(line, sizeof(line),
                    "| %s | %d | %zu | %.4f | %.4f | %.4f | %.1f %% | %.4f | %.1f | %.4f |\n",
                    backend.c_str(), r.densified_keyframes, r.map_points, r.map_accuracy.median_m,
                    r.map_accuracy.mean_m, r.map_accuracy.p90_m, 100 * r.map_accuracy.completeness,
                    r.densify_mae_m, densify_ms, r.ate.ate_sim3_rmse);
      table << line;
    }
    const std::string text = "# s2d evalmap\n\nsequence: " + path + ", poses: " +
                             config.pose_source + "\n\n" + table.str();
    MakeDirectories(out_dir);
    AtomicWriteText(JoinPath(out_dir, "report.md"), text);
    std::printf("%s\nreport: %s\n", text.c_str(), JoinPath(out_dir, "report.md").c_str());
  });
}

}  // namespace s2d::app
