// s2d_bench_fill_pair: how much could a per-pixel choice between the bilateral
// and the Delaunay fill gain? The question behind depth_prefill
// "bilateral+delaunay" (model_spec.h): the two fail in different places, and a
// network that learns which to trust is bounded by the oracles printed here.
// Same crop and samples as `s2d eval` (its seed 7, model geometry 228x304 from
// height 240). RMSE is the mean of per-frame RMSEs over pixels with ground truth.
//
//   s2d_bench_fill_pair [--dataset synthetic:800000:48] [--samples 200[,500...]]
//                       [--sampler uniform|orb|...] [--camera C --register-depth R]
//
// Rows: each fill; their mean (an untrained gated network outputs exactly this);
// the oracle that picks per pixel the better of the two; the oracle that picks
// one blend weight in [0, 1] per BxB block (a gate that is smooth at scale B).
// Then the same for the four fills of depth_prefill "bilateral+delaunay+minmax"
// (the two plus the nearest and farthest sample within one spacing): the
// oracle that picks one of the two, or one of the four, per 8x8 block.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/evaluation.h"
#include "fills/fills.h"
#include "training_data.h"

namespace {

constexpr int kBlocks[] = {4, 8, 16, 32};

// Squared error of the best blend delaunay + t (bilateral - delaunay), t in
// [0, 1], for each block of size b, summed over the frame's valid pixels.
double BlockOracleSquaredError(const cv::Mat& bilateral, const cv::Mat& delaunay, const cv::Mat& gt,
                               int b) {
  double total = 0;
  for (int by = 0; by < gt.rows; by += b) {
    for (int bx = 0; bx < gt.cols; bx += b) {
      double dd = 0, de = 0, ee = 0;  // sum d^2, d e, e^2 with d = bil - del, e = del - gt
      for (int y = by; y < std::min(gt.rows, by + b); ++y) {
        for (int x = bx; x < std::min(gt.cols, bx + b); ++x) {
          const float g = gt.at<float>(y, x);
          if (!(g > 0)) continue;
          const double d = bilateral.at<float>(y, x) - delaunay.at<float>(y, x);
          const double e = delaunay.at<float>(y, x) - g;
          dd += d * d;
          de += d * e;
          ee += e * e;
        }
      }
      const double t = dd > 0 ? std::clamp(-de / dd, 0.0, 1.0) : 0.0;
      total += ee + 2 * t * de + t * t * dd;
    }
  }
  return total;
}

// Squared error, summed over valid pixels, of the oracle that picks for each
// b x b block the candidate with the least squared error there.
double BlockChoiceSquaredError(const std::vector<cv::Mat>& candidates, const cv::Mat& gt, int b) {
  double total = 0;
  for (int by = 0; by < gt.rows; by += b) {
    for (int bx = 0; bx < gt.cols; bx += b) {
      std::vector<double> sq(candidates.size(), 0);
      for (int y = by; y < std::min(gt.rows, by + b); ++y) {
        for (int x = bx; x < std::min(gt.cols, bx + b); ++x) {
          const float g = gt.at<float>(y, x);
          if (!(g > 0)) continue;
          for (size_t j = 0; j < candidates.size(); ++j) {
            const double e = candidates[j].at<float>(y, x) - g;
            sq[j] += e * e;
          }
        }
      }
      total += *std::min_element(sq.begin(), sq.end());
    }
  }
  return total;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset = "synthetic:800000:48";
  std::vector<int> sample_counts = {200};
  std::string sampler_method = s2d::SamplerOptions().method, camera, register_depth;
  CLI::App app{"Headroom of a per-pixel choice between the bilateral and Delaunay fills"};
  app.add_option("--dataset", dataset, "as s2d eval --dataset");
  app.add_option("--samples", sample_counts, "samples per frame, a table per count (comma list)")
      ->delimiter(',')
      ->check(CLI::PositiveNumber);
  app.add_option("--sampler", sampler_method, "as s2d eval --sampler")->capture_default_str();
  app.add_option("--camera", camera, "as s2d eval --camera");
  app.add_option("--register-depth", register_depth, "as s2d eval --register-depth");
  CLI11_PARSE(app, argc, argv);
  try {
    s2d::ModelSpec geometry;  // s2d eval's crop for our models: height 240, centre 228x304
    s2d::SamplerOptions sampler;
    sampler.method = sampler_method;
    s2d::SequenceOptions sequence;
    if (!camera.empty()) sequence.camera = s2d::ParseCamera(camera);
    if (!register_depth.empty())
      sequence.depth_registration = s2d::ParseDepthRegistration(register_depth);
    const uint64_t eval_seed = s2d::EvalOptions().seed;
    s2d::DepthPredictorOptions o;
    o.backend = "bilateral";
    const auto bilateral_fill = s2d::DepthPredictor::Create(o);
    o.backend = "delaunay";
    const auto delaunay_fill = s2d::DepthPredictor::Create(o);

    const auto frames = s2d::LoadEvalFrames(dataset, 0, 2, sequence);  // once for every count
    for (const int samples : sample_counts) {
      sampler.num_samples = samples;
      enum { kBil, kDel, kMean, kPixelOracle, kMin, kMax, kChoice2, kChoice4, kRows };
      std::vector<double> rmse(kRows + std::size(kBlocks), 0);
      for (size_t i = 0; i < frames.size(); ++i) {
        const s2d::train::Sample s = s2d::train::MakeEvalSample(
            frames[i].rgb, frames[i].depth, geometry, sampler,
            s2d::train::MixSeed(eval_seed, i * 100003 + samples));  // as RunEvaluation
        const cv::Mat bil = bilateral_fill->PredictDepth(s.rgb, s.sparse);
        const cv::Mat del = delaunay_fill->PredictDepth(s.rgb, s.sparse);
        cv::Mat window_min, window_max;
        s2d::internal::FillWindowMinMax(s.sparse, del, window_min, window_max);
        std::vector<double> sq(rmse.size(), 0);
        int valid = 0;
        for (int y = 0; y < s.depth.rows; ++y) {
          for (int x = 0; x < s.depth.cols; ++x) {
            const float g = s.depth.at<float>(y, x);
            if (!(g > 0)) continue;
            const double eb = bil.at<float>(y, x) - g, ed = del.at<float>(y, x) - g;
            sq[kBil] += eb * eb;
            sq[kDel] += ed * ed;
            sq[kMean] += 0.25 * (eb + ed) * (eb + ed);
            sq[kPixelOracle] += std::min(eb * eb, ed * ed);
            const double emin = window_min.at<float>(y, x) - g,
                         emax = window_max.at<float>(y, x) - g;
            sq[kMin] += emin * emin;
            sq[kMax] += emax * emax;
            ++valid;
          }
        }
        if (valid == 0) continue;
        for (size_t k = 0; k < std::size(kBlocks); ++k)
          sq[kRows + k] = BlockOracleSquaredError(bil, del, s.depth, kBlocks[k]);
        sq[kChoice2] = BlockChoiceSquaredError({bil, del}, s.depth, 8);
        sq[kChoice4] = BlockChoiceSquaredError({bil, del, window_min, window_max}, s.depth, 8);
        for (size_t k = 0; k < rmse.size(); ++k)
          rmse[k] += std::sqrt(sq[k] / valid) / frames.size();
      }
      std::printf("%s%s, %d samples (sampler %s), %zu frames (s2d eval's crop and samples)\n\n",
                  dataset.c_str(), register_depth.empty() ? "" : " (depth registered)", samples,
                  sampler.method.c_str(), frames.size());
      std::printf("| depth | RMSE (m) | vs bilateral |\n|---|---:|---:|\n");
      const auto row = [&](const std::string& name, double v) {
        std::printf("| %s | %.3f | %.2fx |\n", name.c_str(), v, v / rmse[kBil]);
      };
      row("bilateral fill", rmse[kBil]);
      row("Delaunay fill", rmse[kDel]);
      row("mean of the two (untrained gated net)", rmse[kMean]);
      for (size_t k = 0; k < std::size(kBlocks); ++k)
        row("oracle blend weight per " + std::to_string(kBlocks[k]) + "x" +
                std::to_string(kBlocks[k]) + " block",
            rmse[kRows + k]);
      row("oracle choice per pixel", rmse[kPixelOracle]);
      row("nearest sample within one spacing (window min)", rmse[kMin]);
      row("farthest sample within one spacing (window max)", rmse[kMax]);
      row("oracle choice of one of the two fills per 8x8 block", rmse[kChoice2]);
      row("oracle choice of one of the four fills per 8x8 block", rmse[kChoice4]);
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "s2d_bench_fill_pair: %s\n", e.what());
    return 1;
  }
  return 0;
}
