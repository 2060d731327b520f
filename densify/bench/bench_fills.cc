// s2d_bench_fills: speed and accuracy of the classical fills (no model).
//   s2d_bench_fills [--data ../shared/data] [--runs 15] [--samples 200]
// Speed: median ms per frame of PredictDepth and of TrustedRegion at 228x304 and
// 640x480. Accuracy: RMSE / REL / delta1 at 228x304 on the real frames in
// ../shared/data, m uniform samples, seed = frame index; the frames are cut to
// the network crop exactly as `s2d eval` cuts them (MakeEvalSample: resize to
// height 240, centre crop). Not a test: numbers drift with the machine's load.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/metrics.h"
#include "s2d/core/timing.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/model_spec.h"
#include "s2d/densify/sparse_depth.h"
#include "training_data.h"

namespace s2d {
namespace {

const std::vector<std::string> kFills = {"nearest", "delaunay", "ipbasic", "bilateral"};

struct Frame {
  cv::Mat rgb, depth;
};

// A frame cut to the default network crop (ModelSpec: height 240, 228x304)
// and sampled, as `s2d eval` does it.
struct CroppedFrame {
  cv::Mat rgb, depth, sparse;
};
CroppedFrame ToNetworkCrop(const Frame& f, const SamplerOptions& sampler, uint64_t seed) {
  const train::Sample s = train::MakeEvalSample(f.rgb, f.depth, ModelSpec(), sampler, seed);
  return {s.rgb, s.depth, s.sparse};
}

struct Dataset {
  std::string name;
  std::vector<Frame> frames;
};

std::vector<Dataset> LoadData(const std::string& data) {
  std::vector<Dataset> sets;
  Dataset nyu{"nyu_five", {}};
  for (int i = 1; i <= 5; ++i)
    nyu.frames.push_back(
        {ReadRgb(JoinPath(data, "nyu_five/color/" + std::to_string(i) + ".png")),
         ReadDepth16(JoinPath(data, "nyu_five/depth/" + std::to_string(i) + ".pgm"), 1000)});
  sets.push_back(nyu);
  Dataset icl{"iclnuim_five", {}};
  for (const std::string& name : ListDirectory(JoinPath(data, "iclnuim_five/color")))
    icl.frames.push_back({ReadRgb(JoinPath(data, "iclnuim_five/color/" + name)),
                          ReadDepth16(JoinPath(data, "iclnuim_five/depth/" + name), 5000)});
  sets.push_back(icl);
  Dataset box{"box_sequence", {}};
  for (int i = 15; i <= 113; i += 20) {
    char base[64];
    std::snprintf(base, sizeof(base), "box_sequence/frame-%06d", i);
    box.frames.push_back({ReadRgb(JoinPath(data, std::string(base) + ".color.png")),
                          ReadDepth16(JoinPath(data, std::string(base) + ".depth.png"), 1000)});
  }
  sets.push_back(box);
  return sets;
}

struct Timing {
  double wall_ms = 0;  // median wall-clock time
  double cpu_ms = 0;   // median CPU time of the process (all threads): robust to a loaded machine
};

template <class F>
Timing TimeRuns(int runs, F&& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < runs; ++i) {
    const double c0 = ProcessCpuMs();
    const auto t0 = SteadyClock::now();
    f();
    wall.push_back(MsSince(t0));
    cpu.push_back(ProcessCpuMs() - c0);
  }
  return {Median(wall), Median(cpu)};
}

void Run(const std::string& data, int runs, int samples) {
  const std::vector<Dataset> sets = LoadData(data);
  SamplerOptions sampler;
  sampler.num_samples = samples;

  std::printf(
      "## Speed: median ms per frame over %d runs, %d uniform samples (nyu_five frame 1)\n\n", runs,
      samples);
  std::printf(
      "Wall-clock ms, and in brackets CPU ms of the process (all threads; the\n"
      "wall time on a loaded machine includes waiting for a core).\n\n");
  std::printf(
      "| method | 228x304 fill | 228x304 trusted region | 640x480 fill | 640x480 trusted region "
      "|\n");
  std::printf("|---|---|---|---|---|\n");
  const Frame full = sets[0].frames[0];
  const CroppedFrame small = ToNetworkCrop(full, sampler, 1);
  const cv::Mat& sparse_small = small.sparse;
  const cv::Mat sparse_full = SampleSparseDepth(full.depth, full.rgb, sampler, 1);
  for (const std::string& backend : kFills) {
    DepthPredictorOptions o;
    o.backend = backend;
    const auto fill = DepthPredictor::Create(o);
    fill->PredictDepth(small.rgb, sparse_small);  // warm-up
    fill->PredictDepth(full.rgb, sparse_full);
    const Timing fs = TimeRuns(runs, [&] { fill->PredictDepth(small.rgb, sparse_small); });
    const Timing ts = TimeRuns(runs, [&] { TrustedRegion(sparse_small); });
    const Timing ff = TimeRuns(runs, [&] { fill->PredictDepth(full.rgb, sparse_full); });
    const Timing tf = TimeRuns(runs, [&] { TrustedRegion(sparse_full); });
    std::printf("| %s | %.2f (%.2f) | %.2f (%.2f) | %.2f (%.2f) | %.2f (%.2f) |\n", backend.c_str(),
                fs.wall_ms, fs.cpu_ms, ts.wall_ms, ts.cpu_ms, ff.wall_ms, ff.cpu_ms, tf.wall_ms,
                tf.cpu_ms);
  }

  std::printf("\n## Accuracy at 228x304, %d uniform samples, mean of per-frame metrics\n\n",
              samples);
  std::printf(
      "| data | frames | method | RMSE m | REL | delta1 %% | RMSE m (trusted) | trusted %% |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const Dataset& set : sets) {
    for (const std::string& backend :
         std::vector<std::string>{"constant", "nearest", "delaunay", "ipbasic", "bilateral"}) {
      DepthMetricsAverage all, trusted;
      double trusted_fraction = 0;
      for (size_t i = 0; i < set.frames.size(); ++i) {
        const CroppedFrame f = ToNetworkCrop(set.frames[i], sampler, i);
        const cv::Mat& sparse = f.sparse;
        DensePrediction pred;
        if (backend == "constant") {  // the mean of the samples: a floor to beat
          pred.depth = cv::Mat(sparse.size(), CV_32F, cv::mean(sparse, sparse > 0)[0]);
          pred.trusted = TrustedRegion(sparse);
        } else {
          DepthPredictorOptions o;
          o.backend = backend;
          pred = DepthPredictor::Create(o)->Predict(f.rgb, sparse);
        }
        all.Add(ComputeDepthMetrics(pred.depth, f.depth));
        trusted.Add(ComputeDepthMetrics(pred.depth, f.depth, pred.trusted));
        trusted_fraction += static_cast<double>(cv::countNonZero(pred.trusted)) / sparse.total();
      }
      const DepthMetrics m = all.Mean(), t = trusted.Mean();
      std::printf("| %s | %zu | %s | %.3f | %.3f | %.1f | %.3f | %.0f |\n", set.name.c_str(),
                  set.frames.size(), backend.c_str(), m.rmse, m.rel, 100 * m.delta1, t.rmse,
                  100 * trusted_fraction / set.frames.size());
    }
  }
}

}  // namespace
}  // namespace s2d

int main(int argc, char** argv) {
  CLI::App app{"classical depth fills: speed and accuracy"};
  std::string data = std::string(S2D_SOURCE_DIR) + "/../shared/data";  // beside the repository
  int runs = 15, samples = 200;
  app.add_option("--data", data, "the shared sample data folder")->capture_default_str();
  app.add_option("--runs", runs, "timing runs per case (median)")->capture_default_str();
  app.add_option("--samples", samples, "uniform samples per frame")->capture_default_str();
  int cv_threads = -1;
  app.add_option("--cv-threads", cv_threads, "OpenCV worker threads (-1: OpenCV's default)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (cv_threads >= 0) cv::setNumThreads(cv_threads);
  try {
    s2d::Run(data, std::max(1, runs), samples);
  } catch (const s2d::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
