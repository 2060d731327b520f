// `s2d train --config configs/train_<name>.yaml [--resume] [-o dir]`
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <cstdio>

#include "commands.h"
#include "model_path.h"
#include "s2d/core/error.h"
#include "s2d/densify/training.h"
#include "yaml_config.h"

namespace s2d::app {
namespace {

std::atomic<bool> g_stop{false};

// First Ctrl-C (or SIGTERM): finish the iteration, checkpoint, exit cleanly;
// a second one kills the process as usual.
void HandleStop(int signal_number) {
  g_stop.store(true);
  std::signal(signal_number, SIG_DFL);
}

}  // namespace

void AddTrainCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train", "Train the Sparse-to-Dense network (checkpoints, --resume, Ctrl-C safe)");
  static std::string config_path;
  static std::string output_dir = "train_out";
  static bool resume = false;
  static int max_iterations = 0;
  static int threads = 0;
  static std::string data_root;
  static std::string pack_path;
  static int pack_frames = 0;
  static int pack_jpeg_quality = 95;
  static std::string init_weights;
  cmd->add_option("--config,-c", config_path, "training config (configs/train_*.yaml)")
      ->required();
  cmd->add_option("-o,--output", output_dir,
                  "output folder: checkpoint.pt, model.s2dm, metrics.csv, loss_log.csv, "
                  "curves.png, loss.png")
      ->capture_default_str();
  cmd->add_flag("--resume", resume, "continue from <output>/checkpoint.pt");
  cmd->add_option("--init-weights", init_weights,
                  "start from this model file instead of the config's init_weights (e.g. a "
                  "run of your own, out-train/<run>/model.s2dm, which no config may name)");
  cmd->add_option("--max-iterations", max_iterations,
                  "stop (with a checkpoint) after this many iterations in this run; 0 = no limit");
  cmd->add_option("--threads", threads,
                  "override the config's num_threads (LibTorch threads); 0 = the config's");
  cmd->add_option("--data-root", data_root,
                  "folder the config's relative train_data / val_data folders are in "
                  "(overrides its data_root)");
  cmd->add_option("--pack", pack_path,
                  "do not train: write the frames this config trains on into one file for "
                  "scripts/train_gpu.py (docs/gpu_training.md)");
  cmd->add_option("--pack-frames", pack_frames,
                  "with --pack: this many distinct frames (those with VO landmarks first, "
                  "then drawn as training draws them); 0 = all")
      ->capture_default_str();
  cmd->add_option("--pack-jpeg-quality", pack_jpeg_quality,
                  "with --pack: colour stored as JPEG of this quality; 0 = lossless PNG")
      ->capture_default_str();
  cmd->callback([] {
    TrainConfig config;
    LoadYamlConfig(config_path, config);
    if (threads > 0) config.num_threads = threads;
    if (!data_root.empty()) config.data_root = data_root;
    if (!init_weights.empty()) config.init_weights = init_weights;
    // Like every --model: the working directory, then an installed tree, then the repository.
    config.init_weights = ResolveModelPath(config.init_weights);
    PrintEffectiveConfig("train", config);
    std::fflush(stdout);
    if (!pack_path.empty()) {
      PackOptions pack;
      pack.path = pack_path;
      pack.max_frames = pack_frames;
      pack.jpeg_quality = pack_jpeg_quality;
      const PackReport r = WriteTrainingPack(config, pack);
      std::printf("pack: %s, %d frames (%d from sensors), %d VO landmark sets, %.1f MB\n",
                  pack_path.c_str(), r.frames, r.sensor_frames, r.landmark_sets, r.bytes / 1e6);
      return;
    }
    // OpenMP reads this before main: all we can do is say so.
    if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
      std::fprintf(stderr,
                   "hint: when other programs share the CPU, run with OMP_WAIT_POLICY=PASSIVE "
                   "(one measurement here: 5 vs 35 iterations/min beside a compiler)\n");
    }
    std::signal(SIGINT, HandleStop);
    std::signal(SIGTERM, HandleStop);
    TrainOptions options;
    options.output_dir = output_dir;
    options.resume = resume;
    options.stop = &g_stop;
    options.max_iterations = max_iterations;
    const TrainReport r = RunTraining(config, options);
    std::printf("%s after %lld iterations (%d epochs), last loss %.4f, %.2f images/s\n",
                r.finished ? "finished" : "stopped", static_cast<long long>(r.iterations),
                r.epochs_done, r.last_loss, r.images_per_second);
    std::printf("model: %s\ncheckpoint: %s%s\n", r.model_path.c_str(), r.checkpoint_path.c_str(),
                r.finished ? "" : " (continue with --resume)");
  });
}

}  // namespace s2d::app
