// `s2d synth -o <dir>`: render a procedural indoor RGB-D sequence in TUM layout.
#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "commands.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/synthetic.h"
#include "yaml_config.h"

namespace s2d::app {
namespace {

// A contact sheet at half size. One seed: one row per frame, colour | depth.
// Several seeds: one row per seed (config.seed, +1, ...), colour of the first
// and middle frame | depth of the middle frame.
void WritePreview(const SynthConfig& config, const std::string& path, int rows, int seeds) {
  const int w = std::max(1, config.width / 2), h = std::max(1, config.height / 2);
  const PinholeCamera camera = config.Camera();
  auto half = [&](const cv::Mat& image, int interpolation) {
    cv::Mat out;
    cv::resize(image, out, cv::Size(w, h), 0, 0, interpolation);
    return out;
  };
  auto render = [&](const SyntheticScene& scene, const Trajectory& trajectory, size_t i) {
    RgbdFrame frame = scene.Render(camera, trajectory[i].world_from_cam);
    ApplySensorEffects(config, static_cast<uint64_t>(config.seed) * 1000003ull + i, &frame);
    return frame;
  };
  cv::Mat sheet;
  if (seeds <= 1) {
    const SyntheticScene scene = SyntheticScene::Generate(config, config.seed);
    const Trajectory trajectory = scene.MakeTrajectory(config);
    rows = std::max(1, std::min<int>(rows, static_cast<int>(trajectory.size())));
    sheet = cv::Mat(rows * h, 2 * w, CV_8UC3, cv::Scalar::all(0));
    for (int r = 0; r < rows; ++r) {
      const size_t i = rows == 1 ? 0 : r * (trajectory.size() - 1) / (rows - 1);
      const RgbdFrame frame = render(scene, trajectory, i);
      half(frame.rgb, cv::INTER_AREA).copyTo(sheet(cv::Rect(0, r * h, w, h)));
      half(ColorizeDepth(frame.depth, 0, 10), cv::INTER_NEAREST)
          .copyTo(sheet(cv::Rect(w, r * h, w, h)));
    }
  } else {
    sheet = cv::Mat(seeds * h, 3 * w, CV_8UC3, cv::Scalar::all(0));
    for (int r = 0; r < seeds; ++r) {
      const SyntheticScene scene = SyntheticScene::Generate(config, config.seed + r);
      const Trajectory trajectory = scene.MakeTrajectory(config);
      const RgbdFrame first = render(scene, trajectory, 0);
      const RgbdFrame mid = render(scene, trajectory, trajectory.size() / 2);
      half(first.rgb, cv::INTER_AREA).copyTo(sheet(cv::Rect(0, r * h, w, h)));
      half(mid.rgb, cv::INTER_AREA).copyTo(sheet(cv::Rect(w, r * h, w, h)));
      half(ColorizeDepth(mid.depth, 0, 10), cv::INTER_NEAREST)
          .copyTo(sheet(cv::Rect(2 * w, r * h, w, h)));
    }
  }
  WriteImage(path, sheet, true);
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "synth", "Render a procedural indoor RGB-D sequence (TUM layout, ground-truth poses)");
  static std::string out_dir, config_path;
  static int frames = 0, seed = -1, width = 0, height = 0, threads = 0, preview_rows = 6,
             preview_seeds = 1;
  static bool noise = false, preview = false, preview_only = false;
  cmd->add_option("-o,--output", out_dir, "output folder (rgb/, depth/, rgb.txt, ...)")->required();
  cmd->add_option("--config", config_path, "YAML config (see configs/synth.yaml)");
  cmd->add_option("--frames", frames, "number of frames (overrides the config)");
  cmd->add_option("--seed", seed, "scene seed (overrides the config)");
  cmd->add_option("--width", width, "image width, px (overrides the config)");
  cmd->add_option("--height", height, "image height, px (overrides the config)");
  cmd->add_option("--threads", threads, "rendering threads (overrides the config)");
  cmd->add_flag("--noise", noise,
                "Kinect-like sensor effects: depth noise ~ z^2, holes at depth edges, image "
                "noise, blur");
  cmd->add_flag("--preview", preview,
                "also write <output>/preview.png: a contact sheet of frames (colour | depth)");
  cmd->add_flag("--preview-only", preview_only, "write only <output>/preview.png");
  cmd->add_option("--preview-rows", preview_rows, "frames in the contact sheet")
      ->capture_default_str();
  cmd->add_option("--preview-seeds", preview_seeds,
                  "rooms in the contact sheet (seed, seed + 1, ...; > 1: one row per room)")
      ->capture_default_str();
  cmd->callback([] {
    SynthConfig config;
    if (!config_path.empty()) LoadYamlConfig(config_path, config);
    if (frames > 0) config.num_frames = frames;
    if (seed >= 0) config.seed = seed;
    if (width > 0) config.width = width;
    if (height > 0) config.height = height;
    if (threads > 0) config.num_threads = threads;
    if (noise) config.EnableSensorEffects();
    config.Check();
    PrintEffectiveConfig("synth", config);
    std::fflush(stdout);
    if (!preview_only) {
      const SynthSummary s = WriteSyntheticSequence(config, out_dir);
      std::printf(
          "wrote %s: %d frames %dx%d in %.2f s (%.1f frames/s, %d threads), depth %.2f..%.2f m, "
          "%.1f%% pixels with depth\n"
          "room %.2f x %.2f x %.2f m, %d primitives, %d lights\n",
          out_dir.c_str(), s.frames, config.width, config.height, s.seconds, s.frames_per_second,
          config.num_threads, s.min_depth_m, s.max_depth_m, 100 * s.valid_depth_fraction,
          s.room_size_m.x(), s.room_size_m.y(), s.room_size_m.z(), s.num_primitives, s.num_lights);
    }
    if (preview || preview_only) {
      MakeDirectories(out_dir);
      const std::string path = JoinPath(out_dir, "preview.png");
      WritePreview(config, path, preview_rows, preview_seeds);
      std::printf("wrote %s\n", path.c_str());
    }
  });
}

}  // namespace s2d::app
