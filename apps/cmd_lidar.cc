// `s2d lidar`: LiDAR super-resolution, the paper's second application. A
// 64-beam KITTI scan is split by beam: every k-th beam is the sparse input (a
// simulated low-resolution LiDAR), the other beams are held out as ground
// truth. Each densify backend fills the input and is scored on the held-out
// points only, so no backend ever sees the depth it is evaluated on.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "model_path.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/metrics.h"
#include "s2d/core/progress.h"
#include "s2d/densify/depth_predictor.h"
#include "yaml_config.h"

namespace fs = std::filesystem;

namespace s2d::app {
namespace {

constexpr int kVelodyneBeams = 64;  // HDL-64E

struct LidarOptions {
  std::string kitti_dir;
  std::string out_dir = "out/lidar";
  int keep_beams = 16;
  std::vector<std::string> backends = {"nearest", "delaunay", "ipbasic", "bilateral"};
  std::string model_path;
  int max_frames = 0;

  template <class V>
  void VisitFields(V& v) {
    v("kitti_dir", kitti_dir);
    v("out_dir", out_dir);
    v("keep_beams", keep_beams);
    v("backends", backends);
    v("model_path", model_path);
    v("max_frames", max_frames);
  }
};

// Beam index from elevation. The scan has no ring index, so the elevation range
// of this scan is split into 64 bins of equal point count (the HDL-64E's beams
// are unevenly spaced in angle, but each sweeps about the same number of points).
std::vector<int> EstimateBeamIndices(const cv::Mat& points) {
  const int n = points.rows;
  std::vector<std::pair<float, int>> elevation(n);
  for (int i = 0; i < n; ++i) {
    const float* p = points.ptr<float>(i);
    elevation[i] = {std::atan2(p[2], std::hypot(p[0], p[1])), i};
  }
  std::sort(elevation.begin(), elevation.end());
  std::vector<int> beam(n);
  for (int rank = 0; rank < n; ++rank) {
    beam[elevation[rank].second] =
        std::min(kVelodyneBeams - 1, static_cast<int>(static_cast<int64_t>(rank) *
                                                      kVelodyneBeams / std::max(n, 1)));
  }
  return beam;
}

cv::Mat SelectRows(const cv::Mat& points, const std::vector<int>& beam, int stride, bool keep) {
  cv::Mat out;
  for (int i = 0; i < points.rows; ++i) {
    if ((beam[i] % stride == 0) == keep) out.push_back(points.row(i));
  }
  return out.empty() ? cv::Mat(0, 4, CV_32F) : out;
}

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

void RunLidar(const LidarOptions& o) {
  PrintEffectiveConfig("lidar", o);
  std::fflush(stdout);
  Require(kVelodyneBeams % o.keep_beams == 0 && o.keep_beams > 0 && o.keep_beams < kVelodyneBeams,
          "--beams must divide 64 and be below it (1, 2, 4, 8, 16 or 32), got " +
              std::to_string(o.keep_beams));
  const std::string image_dir = JoinPath(o.kitti_dir, "image_2");
  const std::string velo_dir = JoinPath(o.kitti_dir, "velodyne");
  const std::string calib_dir = JoinPath(o.kitti_dir, "calib");
  for (const std::string& d : {image_dir, velo_dir, calib_dir}) {
    if (!IsDirectory(d)) ThrowFileError(d, "missing (expected a KITTI folder with image_2/, velodyne/, calib/)");
  }
  std::vector<std::string> frames;
  for (const std::string& name : ListDirectory(image_dir)) {
    if (fs::path(name).extension() == ".png") frames.push_back(Stem(name));
  }
  if (frames.empty()) ThrowFileError(image_dir, "no .png images");
  if (o.max_frames > 0 && static_cast<int>(frames.size()) > o.max_frames) frames.resize(o.max_frames);

  std::vector<std::unique_ptr<DepthPredictor>> predictors;
  for (const std::string& backend : o.backends) {
    DepthPredictorOptions options;
    options.backend = backend;
    options.model_path = ResolveModelPath(o.model_path);
    predictors.push_back(DepthPredictor::Create(options));
  }
  MakeDirectories(o.out_dir);
  std::printf("LiDAR super-resolution on %s: %zu frames, input every %d-th of 64 beams (%d beams), "
              "scored on the %d held-out beams\n",
              o.kitti_dir.c_str(), frames.size(), kVelodyneBeams / o.keep_beams, o.keep_beams,
              kVelodyneBeams - o.keep_beams);

  std::vector<DepthMetricsAverage> averages(predictors.size());
  std::vector<std::vector<double>> times_ms(predictors.size());
  double input_points = 0, heldout_points = 0;
  ProgressBar progress("lidar", frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::string& id = frames[f];
    const cv::Mat rgb = ReadRgb(JoinPath(image_dir, id + ".png"));
    const cv::Mat points = ReadVelodyneBin(JoinPath(velo_dir, id + ".bin"));
    const KittiCalibration calib = ReadKittiCalibration(JoinPath(calib_dir, id + ".txt"));
    const std::vector<int> beam = EstimateBeamIndices(points);
    const int stride = kVelodyneBeams / o.keep_beams;
    const cv::Mat input =
        ProjectLidarToCamera2(SelectRows(points, beam, stride, true), calib, rgb.size());
    const cv::Mat heldout =
        ProjectLidarToCamera2(SelectRows(points, beam, stride, false), calib, rgb.size());
    input_points += cv::countNonZero(input);
    heldout_points += cv::countNonZero(heldout);

    // Single-pixel samples vanish when the panel is viewed scaled down: draw them 3x3.
    cv::Mat input_shown;
    cv::dilate(ColorizeDepth(input, 0, 80), input_shown, cv::Mat::ones(3, 3, CV_8U));
    std::vector<cv::Mat> panel_rows = {rgb, input_shown};
    for (size_t b = 0; b < predictors.size(); ++b) {
      const DensePrediction pred = predictors[b]->Predict(rgb, input);
      times_ms[b].push_back(pred.elapsed_ms);
      // Score inside the trusted region (the paper keeps only that part).
      averages[b].Add(ComputeDepthMetrics(pred.depth, heldout, pred.trusted));
      cv::Mat shown = ColorizeDepth(pred.depth, 0, 80);
      shown.setTo(cv::Scalar::all(0), pred.trusted == 0);
      cv::putText(shown, o.backends[b], {10, 30}, cv::FONT_HERSHEY_SIMPLEX, 1.0,
                  cv::Scalar(255, 255, 255), 2);
      panel_rows.push_back(shown);
    }
    cv::Mat panel;
    cv::vconcat(panel_rows, panel);
    WriteRgb(JoinPath(o.out_dir, id + "_panel.png"), panel);
    progress.Update(f + 1);
  }
  progress.Finish();

  std::ostringstream md, csv;
  md << "| backend | RMSE (m) | MAE (m) | REL | delta1 | iRMSE (1/km) | median ms |\n"
     << "|---|---|---|---|---|---|---|\n";
  csv << "backend,rmse_m,mae_m,rel,delta1,delta2,delta3,irmse_per_km,imae_per_km,median_ms\n";
  for (size_t b = 0; b < predictors.size(); ++b) {
    const DepthMetrics m = averages[b].Mean();
    std::vector<double> t = times_ms[b];
    std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
    const double median_ms = t[t.size() / 2];
    char row[512];
    std::snprintf(row, sizeof(row), "| %s | %.3f | %.3f | %.4f | %.4f | %.2f | %.1f |\n",
                  o.backends[b].c_str(), m.rmse, m.mae, m.rel, m.delta1, 1000 * m.irmse, median_ms);
    md << row;
    std::snprintf(row, sizeof(row), "%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.3f\n",
                  o.backends[b].c_str(), m.rmse, m.mae, m.rel, m.delta1, m.delta2, m.delta3,
                  1000 * m.irmse, 1000 * m.imae, median_ms);
    csv << row;
  }
  std::printf("\nmean per frame: %.0f input points, %.0f held-out points\n\n%s",
              input_points / frames.size(), heldout_points / frames.size(), md.str().c_str());
  AtomicWriteText(JoinPath(o.out_dir, "lidar_metrics.csv"), csv.str());
  AtomicWriteText(JoinPath(o.out_dir, "lidar_metrics.md"), md.str());
  std::printf("\nwrote %s/lidar_metrics.{md,csv} and one *_panel.png per frame "
              "(rgb | input | each backend, trusted region only)\n",
              o.out_dir.c_str());
}

}  // namespace

void AddLidarCommand(CLI::App& app) {
  auto options = std::make_shared<LidarOptions>();
  auto* cmd = app.add_subcommand(
      "lidar", "LiDAR super-resolution on KITTI frames: densify a subset of the beams, "
               "score on the held-out beams");
  cmd->add_option("kitti_dir", options->kitti_dir,
                  "KITTI folder with image_2/, velodyne/, calib/ (e.g. ../shared/data/kitti_three)")
      ->required();
  cmd->add_option("-o,--output", options->out_dir, "output folder")->capture_default_str();
  cmd->add_option("--beams", options->keep_beams, "beams kept as input (of 64)")
      ->capture_default_str();
  cmd->add_option("--backend", options->backends, "densify backends to compare")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--model", options->model_path, "model file for the cnn / torchscript backend");
  cmd->add_option("--max-frames", options->max_frames, "use at most this many frames (0 = all)");
  cmd->callback([options] { RunLidar(*options); });
}

}  // namespace s2d::app
