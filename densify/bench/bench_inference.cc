// s2d_bench_inference: median CNN inference time per frame.
// Compares unpool + 5x5 conv against the fast up-projection, with and without
// BN folding, and the three encoder forms (LibTorch NCHW, LibTorch oneDNN
// tensors, our own oneDNN primitives), all in one process and interleaved
// (round-robin per iteration) so that machine speed drift hits every variant
// alike. Besides wall time it reports process CPU time per frame: with
// --threads 1 on a loaded machine that is the stable number (wall time there
// mostly measures the scheduler). --variants picks rows (see --help), --trace
// writes a chrome://tracing file of the last variant's LibTorch ops.
//
//   s2d_bench_inference [--threads 2] [--iters 30] [--layers 18] [--decoder upproj]
//                       [--modality rgbd] [--height 228] [--width 304] [--model M.s2dm]
//                       [--variants 3,5] [--no-backend] [--trace T.json] [--cv-threads N]
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <string>
#include <vector>

#include "network.h"
#include "s2d/core/timing.h"
#include "s2d/densify/depth_predictor.h"

int main(int argc, char** argv) {
  int threads = 2, iters = 30, warmup = 3;
  s2d::ModelSpec spec;  // ResNet-18 UpProj RGBd 228x304
  std::string model_path;
  std::string only;  // comma-separated variant indices; empty = all
  bool backend = true;
  std::string trace_path;  // chrome://tracing file of the last variant's frames
  int cv_threads = -1;     // OpenCV's worker threads (the fills); -1 = OpenCV's default
  CLI::App app{"CNN inference time per frame: each network variant, interleaved"};
  app.add_option("--threads", threads, "LibTorch intra-op threads")->capture_default_str();
  app.add_option("--iters", iters, "timed iterations per variant")->capture_default_str();
  app.add_option("--layers", spec.encoder_layers, "ResNet depth: 18, 34 or 50 (no --model)")
      ->capture_default_str();
  app.add_option("--decoder", spec.decoder, "decoder (no --model)")->capture_default_str();
  app.add_option("--modality", spec.modality, "rgb, rgbd or d (no --model)")->capture_default_str();
  int height = spec.input_height, width = spec.input_width;
  app.add_option("--height", height, "input height, px (no --model)")->capture_default_str();
  app.add_option("--width", width, "input width, px (no --model)")->capture_default_str();
  app.add_option("--model", model_path, "time this model file (*.s2dm) instead of a fresh net");
  std::vector<int> variant_list;
  app.add_option("--variants", variant_list,
                 "rows to run (0 always runs): 0 unpool + conv (the baseline of the ratios), "
                 "1 same + BN folded, 2 fast up-projection, 3 fast + BN folded, 4 same + encoder "
                 "on LibTorch's oneDNN tensors, 5 same + encoder as our own oneDNN primitives "
                 "(what the cnn backend runs)")
      ->delimiter(',');
  bool no_backend = false;
  app.add_flag("--no-backend", no_backend, "skip the whole-backend rows");
  app.add_option("--trace", trace_path, "chrome://tracing file of the last variant's frames");
  app.add_option("--cv-threads", cv_threads, "OpenCV worker threads (-1: OpenCV's default)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spec.input_height = spec.output_height = height;
  spec.input_width = spec.output_width = width;
  backend = !no_backend;
  for (int v : variant_list) only += std::to_string(v) + ",";
  if (!only.empty()) only = "," + only;
  try {
    torch::set_num_threads(threads);
    if (cv_threads >= 0) cv::setNumThreads(cv_threads);
    torch::manual_seed(1);
    s2d::net::SparseToDenseNet base =
        model_path.empty() ? s2d::net::SparseToDenseNet(spec) : s2d::net::LoadModelFile(model_path);
    spec = base->spec();
    const std::string tmp = "/tmp/s2d_bench_inference_" + std::to_string(getpid()) + ".s2dm";
    s2d::net::SaveModelFile(tmp, base, false);

    using Encoder = s2d::net::SparseToDenseNetImpl::InferenceEncoder;
    struct Variant {
      std::string name;
      bool fold, fast;
      Encoder encoder;
      s2d::net::SparseToDenseNet net{nullptr};
      std::vector<double> ms, cpu_ms;
    };
    std::vector<Variant> all = {
        {"unpool + conv", false, false, Encoder::kAten},
        {"unpool + conv, BN folded", true, false, Encoder::kAten},
        {"fast up-projection", false, true, Encoder::kAten},
        {"fast up-projection, BN folded", true, true, Encoder::kAten},
        {"fast + folded, encoder on LibTorch oneDNN tensors", true, true, Encoder::kAtenOneDnn},
        {"fast + folded, encoder as own oneDNN primitives (shipped)", true, true,
         Encoder::kOneDnn}};
    std::vector<Variant> variants;
    for (size_t i = 0; i < all.size(); ++i) {
      // The baseline (0) always runs: ratios and the output check need it.
      if (i == 0 || only.empty() || only.find("," + std::to_string(i) + ",") != std::string::npos) {
        variants.push_back(all[i]);
      }
    }
    for (auto& v : variants) {
      v.net = s2d::net::LoadModelFile(tmp);
      v.net->PrepareForInference(v.fold, v.fast, v.encoder);
    }
    std::remove(tmp.c_str());
    torch::Tensor x = torch::randn({1, spec.InputChannels(), spec.input_height, spec.input_width});
    if (spec.UsesDepth()) {
      auto d = x.narrow(1, spec.RgbChannels(), 1);  // the (first) depth channel
      d.copy_((torch::rand_like(d) < 0.003).to(torch::kFloat32) * 3.0);  // ~200 samples
    }
    torch::InferenceMode inference;
    // Machine-speed probe, timed in the same rounds: one 3x3 conv, 128 -> 128
    // channels on 57x76 (the size of ResNet layer1 at 228x304), 1.28 GFLOP.
    const torch::Tensor probe_x = torch::randn({1, 128, 57, 76});
    const torch::Tensor probe_w = torch::randn({128, 128, 3, 3});
    const double probe_gflop = 2.0 * 128 * 128 * 9 * 57 * 76 / 1e9;
    std::vector<double> probe_ms;
    const torch::Tensor reference = variants[0].net->forward(x);
    double max_diff = 0;
    for (int it = 0; it < warmup + iters; ++it) {
      {
        const auto start = s2d::SteadyClock::now();
        at::conv2d(probe_x, probe_w, {}, 1, 1);
        const double ms = s2d::MsSince(start);
        if (it >= warmup) probe_ms.push_back(ms);
      }
      for (auto& v : variants) {
        const double cpu_start = s2d::ProcessCpuMs();
        const auto start = s2d::SteadyClock::now();
        torch::Tensor y = v.net->forward(x);
        const double ms = s2d::MsSince(start);
        if (it >= warmup) {
          v.ms.push_back(ms);
          v.cpu_ms.push_back(s2d::ProcessCpuMs() - cpu_start);
        }
        if (it == 0) max_diff = std::max(max_diff, (y - reference).abs().max().item<double>());
      }
    }

    if (!trace_path.empty()) {
      torch::autograd::profiler::RecordProfile profile(trace_path);
      for (int it = 0; it < 5; ++it) variants.back().net->forward(x);
    }

    // The whole cnn backend on a 640x480 frame (resize to 240x320, network on
    // the full resized frame, resize back), fast + folded as it ships.
    // Interleaved with the shipped network alone on the resized frame's size,
    // so the difference is the backend's pre- and post-processing (resize,
    // sample moving, input tensor incl. any classical pre-fill, resize back).
    std::vector<double> backend_ms, backend_cpu, net240_ms, net240_cpu;
    if (backend) {
      const std::string path = "/tmp/s2d_bench_backend_" + std::to_string(getpid()) + ".s2dm";
      s2d::net::SaveModelFile(path, base, false);
      s2d::DepthPredictorOptions options;
      options.backend = "cnn";
      options.model_path = path;
      options.num_threads = threads;
      auto predictor = s2d::DepthPredictor::Create(options);
      s2d::net::SparseToDenseNet net240 = s2d::net::LoadModelFile(path);
      net240->PrepareForInference(true, true);
      std::remove(path.c_str());
      const torch::Tensor x240 = torch::randn({1, spec.InputChannels(), 240, 320});
      cv::Mat rgb(480, 640, CV_8UC3), sparse(480, 640, CV_32F, cv::Scalar(0));
      cv::randu(rgb, 0, 255);
      cv::RNG rng(2);
      for (int i = 0; i < 200; ++i)
        sparse.at<float>(rng.uniform(0, 480), rng.uniform(0, 640)) = rng.uniform(0.5f, 5.f);
      for (int it = 0; it < warmup + iters / 2; ++it) {
        for (int which = 0; which < 2; ++which) {
          const double cpu_start = s2d::ProcessCpuMs();
          const auto start = s2d::SteadyClock::now();
          if (which == 0) {
            predictor->PredictDepth(rgb, sparse);
          } else {
            net240->Forward(x240, 240, 320);
          }
          const double ms = s2d::MsSince(start);
          if (it < warmup) continue;
          (which == 0 ? backend_ms : net240_ms).push_back(ms);
          (which == 0 ? backend_cpu : net240_cpu).push_back(s2d::ProcessCpuMs() - cpu_start);
        }
      }
    }

    std::printf("ResNet-%d %s %s %dx%d, %d threads, %d iterations (median ms per frame)\n\n",
                spec.encoder_layers, spec.decoder.c_str(), spec.modality.c_str(), spec.input_height,
                spec.input_width, threads, iters);
    std::printf(
        "| variant | median ms | min ms | speed-up vs unpool | median CPU ms | "
        "CPU speed-up |\n|---|---|---|---|---|---|\n");
    const double base_ms = s2d::Median(variants[0].ms), base_cpu = s2d::Median(variants[0].cpu_ms);
    for (const auto& v : variants) {
      const double m = s2d::Median(v.ms), c = s2d::Median(v.cpu_ms);
      std::printf("| %s | %.1f | %.1f | %.2fx | %.1f | %.2fx |\n", v.name.c_str(), m,
                  *std::min_element(v.ms.begin(), v.ms.end()), base_ms / m, c, base_cpu / c);
    }
    if (backend) {
      std::printf("| cnn backend, 640x480 frame (network at 240x320) | %.1f | %.1f | | %.1f | |\n",
                  s2d::Median(backend_ms), *std::min_element(backend_ms.begin(), backend_ms.end()),
                  s2d::Median(backend_cpu));
      std::printf("| shipped network alone at 240x320 | %.1f | %.1f | | %.1f | |\n",
                  s2d::Median(net240_ms), *std::min_element(net240_ms.begin(), net240_ms.end()),
                  s2d::Median(net240_cpu));
    }
    std::printf("\nmax |output - unpool output| over variants: %.2g (max |output| %.3g%s)\n",
                max_diff, reference.abs().max().item<double>(),
                model_path.empty() ? "; untrained weights, so the scale is arbitrary" : "");
    std::printf(
        "machine probe (3x3 conv, %.2f GFLOP): median %.1f ms = %.0f GFLOP/s "
        "(this machine is shared; compare rows only within one run)\n",
        probe_gflop, s2d::Median(probe_ms), probe_gflop / s2d::Median(probe_ms) * 1e3);
  } catch (const std::exception& e) {
    std::cerr << "s2d_bench_inference: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
