// `s2d densify`: one image + sparse depth -> dense depth (16-bit PNG, mm) and a
// preview (rgb | sparse | dense | trusted). The sparse input is a 16-bit PNG
// (--sparse) or is sampled from a dense depth image (--depth + --samples), in
// which case the metrics against that depth are printed too. Beside -o out.png:
// out_trusted.png (8-bit mask), out_preview.png, and out_sparse.png when sampled.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "model_path.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/limits.h"
#include "s2d/core/metrics.h"
#include "s2d/core/text.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/sparse_depth.h"
#include "yaml_config.h"

namespace s2d::app {
namespace {

struct DensifyArgs {
  std::string config_path;
  std::string rgb_path, sparse_path, depth_path, output_path;
  double sparse_scale = 1000;  // 16-bit units per metre of --sparse
  double depth_scale = 1000;   // 16-bit units per metre of --depth
  std::string backend, model_path;
  double max_distance_px = 0;
  bool max_distance_given = false;  // else the config's value
  int threads = 0;
  bool threads_given = false;  // else the config's value
  SamplerOptions sampler;
  uint64_t seed = 0;
};

// ("dir/out.png", "_preview.png") -> "dir/out_preview.png".
std::string SiblingPath(const std::string& output_path, const std::string& suffix) {
  const std::filesystem::path p(output_path);
  return (p.parent_path() / (p.stem().string() + suffix)).string();
}

cv::Mat Labelled(cv::Mat panel, const std::string& text) {
  const double scale = std::max(0.4, panel.cols / 640.0);
  const cv::Point at(8, static_cast<int>(24 * scale));
  const int thickness = std::max(1, static_cast<int>(2 * scale));
  // Black outline, white text: readable on any background.
  cv::putText(panel, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.7 * scale, cv::Scalar::all(0),
              thickness + 2, cv::LINE_AA);
  cv::putText(panel, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.7 * scale, cv::Scalar::all(255),
              thickness, cv::LINE_AA);
  return panel;
}

// rgb | sparse (dilated so single pixels show) | dense | dense inside the trusted
// region, dimmed outside; one depth colour scale for all.
cv::Mat Preview(const cv::Mat& rgb, const cv::Mat& sparse, const DensePrediction& pred) {
  double max_m = 0;
  cv::minMaxLoc(pred.depth, nullptr, &max_m);
  double sparse_max = 0;
  cv::minMaxLoc(sparse, nullptr, &sparse_max);
  max_m = std::max(1e-3, sparse_max > 0 ? 1.05 * sparse_max : max_m);
  const cv::Size size = sparse.size();
  cv::Mat rgb_panel = rgb.empty() ? cv::Mat(size, CV_8UC3, cv::Scalar::all(64)) : rgb.clone();
  // Grow each sample to a dot; where dots overlap the nearer sample wins (erode
  // = min over the dot, with "no sample" as +inf).
  cv::Mat grown = sparse.clone();
  grown.setTo(std::numeric_limits<float>::infinity(), sparse <= 0);
  const int radius = std::max(1, size.width / 200);
  cv::erode(grown, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                                    cv::Size(2 * radius + 1, 2 * radius + 1)));
  grown.setTo(0, grown == std::numeric_limits<float>::infinity());
  const cv::Mat sparse_panel = ColorizeDepth(grown, 0, max_m);
  const cv::Mat dense_panel = ColorizeDepth(pred.depth, 0, max_m);
  cv::Mat trusted_panel = dense_panel * 0.25;
  dense_panel.copyTo(trusted_panel, pred.trusted);
  cv::Mat sheet;
  cv::hconcat(std::vector<cv::Mat>{Labelled(rgb_panel, "rgb"),
                                   Labelled(sparse_panel.clone(), "sparse"),
                                   Labelled(dense_panel.clone(), "dense"),
                                   Labelled(trusted_panel, "trusted")},
              sheet);
  return sheet;
}

void PrintMetrics(const char* what, const DepthMetrics& m) {
  std::printf("| %-8s | %8.4f | %8.4f | %8.4f | %8.4f | %6.2f | %6.2f | %6.2f | %8zu |\n", what,
              m.rmse, m.mae, m.rel, m.irmse, 100 * m.delta1, 100 * m.delta2, 100 * m.delta3,
              m.valid_pixels);
}

// Before any work: a folder, a missing folder or a format OpenCV cannot write
// would otherwise fail only after the whole computation.
void CheckOutputPath(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  if (fs::is_directory(p)) {
    ThrowFileError(path, "-o names a folder; give the output file, e.g. " +
                             (p / "dense.png").string());
  }
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".png") ThrowFileError(path, "-o must be a .png file (16-bit depth, millimetres)");
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir)) ThrowFileError(path, "-o: folder " + dir.string() + " does not exist");
  if (access(dir.c_str(), W_OK) != 0) {
    ThrowFileError(path, "-o: folder " + dir.string() + " is not writable");
  }
}

void RunDensify(const DensifyArgs& args) {
  DepthPredictorOptions options;
  if (!args.config_path.empty()) LoadYamlConfig(args.config_path, options);
  if (!args.backend.empty()) options.backend = args.backend;
  if (!args.model_path.empty()) options.model_path = args.model_path;
  // The cnn backend with no model named runs the shipped one.
  if (options.backend == "cnn" && options.model_path.empty()) options.model_path = kShippedModel;
  options.model_path = ResolveModelPath(options.model_path);
  if (args.max_distance_given) {
    if (!(args.max_distance_px >= 0) || !std::isfinite(args.max_distance_px)) {
      throw Error("--max-distance-px " + std::to_string(args.max_distance_px) +
                  ": must be finite and >= 0 (0 = no cap)");
    }
    options.max_distance_to_sample_px = args.max_distance_px;
  }
  if (args.threads_given) {
    if (args.threads < 1) throw Error("--threads " + std::to_string(args.threads) + ": must be >= 1");
    options.num_threads = args.threads;
  }
  options.Check();
  PrintEffectiveConfig("densify", options);
  if (options.backend == "torchscript" && options.model_path.empty())
    throw Error("--backend torchscript needs --model <traced module .pt>");
  if (args.sparse_path.empty() && args.depth_path.empty())
    throw Error("give --sparse <16-bit png> or --depth <dense depth png> (to sample from)");
  CheckPositiveFinite(args.depth_scale, "densify", "--depth-scale");
  CheckPositiveFinite(args.sparse_scale, "densify", "--sparse-scale");
  if (args.sparse_path.empty() && args.sampler.num_samples < 1) {
    throw Error("--samples " + std::to_string(args.sampler.num_samples) +
                ": must be >= 1 (the sparse input is sampled from --depth)");
  }
  CheckOutputPath(args.output_path);
  cv::Mat rgb;
  if (!args.rgb_path.empty()) rgb = ReadRgb(args.rgb_path);
  cv::Mat gt;
  if (!args.depth_path.empty())
    gt = ReadDepth16(args.depth_path, args.depth_scale, -1, rgb.empty() ? cv::Size() : rgb.size());
  cv::Mat sparse;
  if (!args.sparse_path.empty()) {
    const cv::Size expected = !rgb.empty() ? rgb.size() : gt.size();
    sparse = ReadDepth16(args.sparse_path, args.sparse_scale, -1, expected);
  }
  // Inputs read (cheap checks first), the model loaded and verified, and only
  // then anything written.
  const std::unique_ptr<DepthPredictor> predictor = DepthPredictor::Create(options);
  if (predictor->NeedsRgb() && rgb.empty())
    throw Error("backend " + predictor->Name() + " needs the colour image: pass --rgb");
  const std::string sparse_out = SiblingPath(args.output_path, "_sparse.png");
  if (sparse.empty()) {
    args.sampler.Check();
    sparse = SampleSparseDepth(gt, rgb, args.sampler, args.seed);
    std::printf("sampled %d points from %s (%s, m = %d, seed %llu) -> %s\n", CountSamples(sparse),
                args.depth_path.c_str(), args.sampler.method.c_str(), args.sampler.num_samples,
                static_cast<unsigned long long>(args.seed), sparse_out.c_str());
  }

  // The first call may include one-off costs (allocation, model warm-up).
  const DensePrediction pred = predictor->Predict(rgb, sparse);
  std::printf("%s: %dx%d, %d samples, %.1f%% trusted, %.2f ms\n", predictor->Name().c_str(),
              sparse.cols, sparse.rows, CountSamples(sparse),
              100.0 * cv::countNonZero(pred.trusted) / pred.trusted.total(), pred.elapsed_ms);

  // The files of one run land as one unit: staged, then the previous run's
  // four files out (a run with --sparse writes no _sparse.png, and an older
  // one must not stay beside the new depth) and these in (RunOutputs; no
  // manifest, the folder is the user's).
  const cv::Mat preview = Preview(rgb, sparse, pred);
  const std::filesystem::path out_path(args.output_path);
  const std::string name = out_path.filename().string(), stem = out_path.stem().string();
  std::vector<std::string> owned;
  for (const std::string& file : {name, stem + "_sparse.png", stem + "_preview.png", stem + "_trusted.png"}) {
    // A repeat run reads the earlier <stem>_sparse.png (--sparse): an input is not stale.
    std::error_code ec;
    const std::string path = (out_path.parent_path() / file).string();
    const bool is_input = !args.sparse_path.empty() && std::filesystem::equivalent(path, args.sparse_path, ec);
    if (!is_input) owned.push_back(file);
  }
  RunOutputs outputs(out_path.parent_path().string(), owned, "");
  // Saved so that the run can be repeated with --sparse.
  if (args.sparse_path.empty()) WriteDepth16(outputs.Path(stem + "_sparse.png"), sparse, 1000);
  WriteDepth16(outputs.Path(name), pred.depth, 1000);
  const std::string preview_path = SiblingPath(args.output_path, "_preview.png");
  const std::string trusted_path = SiblingPath(args.output_path, "_trusted.png");
  WriteImage(outputs.Path(stem + "_preview.png"), preview, true);
  WriteImage(outputs.Path(stem + "_trusted.png"), pred.trusted, false);
  outputs.Commit();
  std::printf("wrote %s (16-bit, mm), %s (mask, 255 = trusted) and %s\n",
              args.output_path.c_str(), trusted_path.c_str(), preview_path.c_str());

  if (!gt.empty()) {
    std::printf("\n| region   |   RMSE m |    MAE m |      REL | iRMSE/m | d1 %%  | d2 %%  | d3 %%  |   pixels |\n");
    std::printf("|----------|----------|----------|----------|----------|--------|--------|--------|----------|\n");
    PrintMetrics("all", ComputeDepthMetrics(pred.depth, gt));
    PrintMetrics("trusted", ComputeDepthMetrics(pred.depth, gt, pred.trusted));
  }
}

}  // namespace

void AddDensifyCommand(CLI::App& app) {
  // One set of arguments per registration (tests build several apps).
  auto args_ptr = std::make_shared<DensifyArgs>();
  DensifyArgs& args = *args_ptr;
  auto* cmd = app.add_subcommand(
      "densify", "dense depth from one image and sparse depth (16-bit PNG + preview)");
  cmd->add_option("--config,-c", args.config_path, "predictor config (configs/densify.yaml)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--rgb", args.rgb_path, "colour image")->check(CLI::ExistingFile);
  cmd->add_option("--sparse", args.sparse_path, "sparse depth, 16-bit PNG, 0 = none")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sparse-scale", args.sparse_scale, "--sparse units per metre")
      ->capture_default_str();
  cmd->add_option("--depth", args.depth_path,
                  "dense depth (16-bit PNG/PGM): sample the sparse input from it "
                  "(without --sparse) and print metrics against it")
      ->check(CLI::ExistingFile);
  cmd->add_option("--depth-scale", args.depth_scale, "--depth units per metre")
      ->capture_default_str();
  cmd->add_option("--samples", args.sampler.num_samples, "number of samples for --depth")
      ->capture_default_str();
  cmd->add_option("--sampler", args.sampler.method,
                  "sampler for --depth: " + Join(SamplerMethods(), ", "))
      ->capture_default_str();
  cmd->add_option("--lidar-beams", args.sampler.lidar_beams, "beams for --sampler lidar")
      ->capture_default_str();
  cmd->add_option("--seed", args.seed, "sampler seed")->capture_default_str();
  cmd->add_option("--backend", args.backend,
                  Join(DepthPredictor::AvailableBackends(), "|") + " (default: the config's, cnn)");
  cmd->add_option("--model", args.model_path,
                  "model file for cnn / torchscript (cnn default: the shipped model, " +
                      std::string(kShippedModel) + ")");
  cmd->add_option("--max-distance-px", args.max_distance_px,
                  "trusted region: also within this distance of a sample (px, 0 = no cap)")
      ->each([&args](const std::string&) { args.max_distance_given = true; });
  cmd->add_option("--threads", args.threads, "intra-op threads for the network backends")
      ->each([&args](const std::string&) { args.threads_given = true; });
  cmd->add_option("-o,--output", args.output_path, "output depth PNG (16-bit, mm)")->required();
  cmd->callback([args_ptr] { RunDensify(*args_ptr); });
}

}  // namespace s2d::app
