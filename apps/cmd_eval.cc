// `s2d eval --model M | --method <classical> ... --dataset D --samples 0,20,50,200,500`
#include <cstdio>

#include "commands.h"
#include "model_path.h"
#include "s2d/core/error.h"
#include "s2d/core/text.h"
#include "s2d/densify/evaluation.h"
#include "yaml_config.h"

namespace s2d::app {
namespace {

// What one run evaluates, as the command prints it before it starts (the
// models as resolved, so the log says which file was read).
struct EvalRun {
  std::vector<std::string> models;
  std::vector<std::string> methods;
  std::string dataset;
  std::string camera, register_depth;  // "" = as the dataset has them
  std::vector<int> samples;
  SamplerOptions sampler;
  int max_frames = 0;
  int threads = 2;
  int panels = 3;
  uint64_t seed = 7;
  std::string output;

  template <class V>
  void VisitFields(V& v) {
    v("models", models);
    v("methods", methods);
    v("dataset", dataset);
    v("camera", camera);
    v("register_depth", register_depth);
    v("samples", samples);
    v("sampler", sampler);
    v("max_frames", max_frames);
    v("threads", threads);
    v("panels", panels);
    v("seed", seed);
    v("output", output);
  }
};

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "eval", "Evaluate models and classical fills side by side (the paper's table, fig. 7)");
  // Reset on each registration: a process may parse more than one command line (tests).
  static std::vector<std::string> models, methods;
  static std::string dataset, samples_text, camera, register_depth;
  static EvalOptions options;
  models.clear(), methods.clear();
  dataset.clear(), camera.clear(), register_depth.clear();
  samples_text = "0,20,50,200,500";
  options = EvalOptions();
  cmd->add_option("--model", models, "trained model file(s) (.s2dm)");
  cmd->add_option("--method", methods,
                  "classical fill(s): nearest, delaunay, ipbasic, bilateral (comma or repeat)")
      ->delimiter(',');
  cmd->add_option("--dataset,-d", dataset,
                  "sequence folder with ground-truth depth, or "
                  "synthetic:<seed>:<frames>[:<plain wall chance>]")
      ->required();
  cmd->add_option("--camera", camera, kCameraHelp);
  cmd->add_option("--register-depth", register_depth, kRegisterDepthHelp);
  cmd->add_option("--samples", samples_text, "comma-separated sample counts")
      ->capture_default_str();
  cmd->add_option("--sampler", options.sampler.method,
                  "uniform, exact, orb, edge, lidar")
      ->capture_default_str();
  cmd->add_option("--max-frames", options.max_frames, "at most this many frames (0 = all)");
  cmd->add_option("--threads", options.num_threads, "threads")->capture_default_str();
  cmd->add_option("--panels", options.num_panels, "frames with a panel PNG")
      ->capture_default_str();
  cmd->add_option("--seed", options.seed, "sampling seed")->capture_default_str();
  cmd->add_option("--confidence-disagreement", options.confidence_disagreement,
                  "sparsification curves: the confidence also halves per this relative "
                  "difference from the Delaunay fill (the delaunay fill: from the nearest "
                  "fill), as densify.confidence_disagreement; 0 = off")
      ->capture_default_str();
  cmd->add_option("-o,--output", options.output_dir,
                  "folder for eval.csv, eval.md, per_frame.csv, accuracy_vs_samples.png, "
                  "panel_*.png");
  cmd->callback([] {
    options.methods.clear();
    for (const auto& m : models) options.methods.push_back("model:" + ResolveModelPath(m));
    for (const auto& m : methods) options.methods.push_back(m);
    options.dataset = dataset;
    options.sequence = ParseSequenceOptions("", camera, register_depth);
    options.samples.clear();
    for (const std::string& item : Split(samples_text, ',')) {
      int value = -1;
      try {
        size_t used = 0;
        value = std::stoi(item, &used);
        if (used != item.size()) value = -1;
      } catch (const std::exception&) {
      }
      // 0 is valid (the RGB-only point of the paper's curves).
      if (value < 0) throw Error("--samples: '" + item + "' is not an integer >= 0");
      options.samples.push_back(value);
    }
    EvalRun run;
    for (const auto& m : models) run.models.push_back(ResolveModelPath(m));
    run.methods = methods;
    run.dataset = options.dataset;
    run.camera = camera;
    run.register_depth = register_depth;
    run.samples = options.samples;
    run.sampler = options.sampler;
    run.max_frames = options.max_frames;
    run.threads = options.num_threads;
    run.panels = options.num_panels;
    run.seed = options.seed;
    run.output = options.output_dir;
    PrintEffectiveConfig("eval", run);
    std::fflush(stdout);
    const EvalReport report = RunEvaluation(options);
    std::printf("# %s, sampler %s\n\n%s", report.dataset.c_str(),
                options.sampler.method.c_str(), EvalTableMarkdown(report).c_str());
    if (!options.output_dir.empty())
      std::printf(
          "\nwrote %s/{eval.csv,eval.md,per_frame.csv,accuracy_vs_samples.png,panel_*.png}\n",
          options.output_dir.c_str());
  });
}

}  // namespace s2d::app
