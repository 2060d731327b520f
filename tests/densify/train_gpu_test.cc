// scripts/train_gpu.py against the C++ it stands in for: its fills and network
// predict what the cnn backend predicts, its augmentation, samplers and
// losses are training's, and a pack written by `s2d train --pack` trains into
// a model file the cnn backend loads. Runs Debian's python3 (torch, scipy, cv2).
#define S2D_TRAINING_WITH_TORCH  // for train::MaskedLoss
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <sstream>

#include "augmentation.h"
#include "kitchen_keyframes.h"
#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/model_file.h"
#include "s2d/densify/sparse_depth.h"
#include "s2d/densify/training.h"
#include "testing/testing.h"
#include "training_data.h"
#include "training_internal.h"

namespace s2d {
namespace {

constexpr char kPython[] = "/usr/bin/python3";

std::string Script() { return testing::SourceDir() + "/scripts/train_gpu.py"; }
std::string ShippedModel() {
  return testing::SourceDir() + "/models/s2d_rgbd_r18_upproj_synth.s2dm";
}

bool PythonModulesAvailable() {
  static const bool ok =
      std::system((std::string(kPython) + " -c 'import torch, scipy.spatial, cv2' >/dev/null 2>&1")
                      .c_str()) == 0;
  return ok;
}

#define REQUIRE_PYTHON()                                                   \
  if (!PythonModulesAvailable())                                           \
  GTEST_SKIP() << kPython                                                  \
               << " lacks torch, scipy or cv2 (scripts/setup.sh installs " \
                  "python3-torch python3-scipy python3-opencv)"

// Python code run with train_gpu's functions in scope (as T).
int RunPython(const std::string& code, std::string* output) {
  const std::string dir = testing::MakeTempDir();
  const std::string path = JoinPath(dir, "snippet.py");
  AtomicWriteText(path, "import sys\nsys.path.insert(0, '" + testing::SourceDir() +
                            "/scripts')\nimport numpy as np, cv2\nimport train_gpu as T\n" + code);
  return testing::RunShell(std::string(kPython) + " " + path, output);
}

cv::Mat KitchenRgb(int frame) {
  return OpenSequence(testing::SharedData("kitchen_sequence"))->Frame(frame).rgb;
}
cv::Mat KitchenDepth(int frame) {
  return OpenSequence(testing::SharedData("kitchen_sequence"))->Frame(frame).depth;
}

void WriteRgb(const std::string& path, const cv::Mat& rgb) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite(path, bgr));
}

void WriteSparseMm(const std::string& path, const cv::Mat& sparse_m) {
  cv::Mat mm;
  sparse_m.convertTo(mm, CV_16U, 1000.0);
  ASSERT_TRUE(cv::imwrite(path, mm));
}

// The script's prediction on a real frame is the cnn backend's: same fills,
// same network, same resize, to a few millimetres.
TEST(TrainGpuScript, PredictsWhatTheCnnBackendPredicts) {
  REQUIRE_PYTHON();
  const cv::Mat rgb = KitchenRgb(450), depth = KitchenDepth(450);
  // The shipped net, and the same weights as a relative-depth net (depth
  // divided by the frame's mean on the way in, multiplied on the way out).
  ModelFile relative = ReadModelFile(ShippedModel());
  relative.spec.normalise_depth_to = 2.5;
  const std::string relative_path = JoinPath(testing::MakeTempDir(), "relative.s2dm");
  WriteModelFile(relative_path, relative, /*fp16_storage=*/true);
  // Uniform samples, and the clustered VO-like corners (Delaunay's long
  // triangles, the bilateral fill's empty reaches, the window min / max).
  for (const auto& [method, model] : std::vector<std::pair<std::string, std::string>>{
           {"uniform", ShippedModel()}, {"vo", ShippedModel()}, {"vo", relative_path}}) {
    SCOPED_TRACE(method + " samples, " + model);
    DepthPredictorOptions options;
    options.model_path = model;
    auto cnn = DepthPredictor::Create(options);
    SamplerOptions sampler;
    sampler.method = method;
    sampler.num_samples = 250;
    const cv::Mat sparse = SampleSparseDepth(depth, rgb, sampler, 7);
    cv::Mat sparse_mm_exact;  // what the script reads back: whole millimetres
    sparse.convertTo(sparse_mm_exact, CV_16U, 1000.0);
    cv::Mat sparse_read;
    sparse_mm_exact.convertTo(sparse_read, CV_32F, 1e-3);
    const cv::Mat ours = cnn->PredictDepth(rgb, sparse_read);

    const std::string dir = testing::MakeTempDir();
    WriteRgb(JoinPath(dir, "rgb.png"), rgb);
    WriteSparseMm(JoinPath(dir, "sparse.png"), sparse_read);
    std::string out;
    ASSERT_EQ(
        testing::RunShell(std::string(kPython) + " " + Script() + " predict " + model + " --rgb " +
                              JoinPath(dir, "rgb.png") + " --sparse " +
                              JoinPath(dir, "sparse.png") + " -o " + JoinPath(dir, "depth.png"),
                          &out),
        0)
        << out;
    cv::Mat theirs = cv::imread(JoinPath(dir, "depth.png"), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(theirs.type(), CV_16U) << out;
    theirs.convertTo(theirs, CV_32F, 1e-3);
    ASSERT_EQ(theirs.size(), ours.size());
    std::vector<double> relative;
    for (int y = 0; y < ours.rows; ++y)
      for (int x = 0; x < ours.cols; ++x)
        relative.push_back(std::abs(theirs.at<float>(y, x) - ours.at<float>(y, x)) /
                           std::max(0.1f, ours.at<float>(y, x)));
    std::sort(relative.begin(), relative.end());
    // The PNG rounds to 1 mm (0.05 % at 1 m); Delaunay ties on co-circular
    // samples may split a quad the other way.
    EXPECT_LT(relative[relative.size() / 2], 0.001) << method;
    EXPECT_LT(relative[relative.size() * 99 / 100], 0.005) << method;
    EXPECT_LT(relative.back(), 0.05) << method;
  }
}

// The augmentation matrix, the colour jitter and the corner samplers are the
// ones `s2d train` draws with.
TEST(TrainGpuScript, AugmentsAndSamplesAsTraining) {
  REQUIRE_PYTHON();
  const cv::Size frame(320, 240), crop(304, 228);
  for (const auto& [scale, rotation, flip] : std::vector<std::tuple<double, double, bool>>{
           {1.0, 0.0, false}, {1.37, -4.2, true}, {1.5, 5.0, false}}) {
    train::AugmentParams params;
    params.scale = scale;
    params.rotation_deg = rotation;
    params.flip = flip;
    const cv::Matx23d want = train::AugmentTransform(frame, params, 240, crop);
    std::ostringstream code;
    code << "m = T.augment_transform((320, 240), " << scale << ", " << rotation << ", "
         << (flip ? "True" : "False") << ", 240, (304, 228))\nprint(' '.join('%.9f' % v for v in "
         << "m.ravel()))\n";
    std::string out;
    ASSERT_EQ(RunPython(code.str(), &out), 0) << out;
    std::istringstream in(out);
    for (int i = 0; i < 6; ++i) {
      double v = NAN;
      in >> v;
      EXPECT_NEAR(v, want(i / 3, i % 3), 1e-6) << "entry " << i << " of scale " << scale;
    }
  }

  const std::string dir = testing::MakeTempDir();
  cv::Mat rgb, depth;
  cv::resize(KitchenRgb(200), rgb, frame, 0, 0, cv::INTER_AREA);
  cv::resize(KitchenDepth(200), depth, frame, 0, 0, cv::INTER_NEAREST);
  WriteRgb(JoinPath(dir, "rgb.png"), rgb);
  cv::Mat depth_mm;
  depth.convertTo(depth_mm, CV_16U, 1000.0);
  ASSERT_TRUE(cv::imwrite(JoinPath(dir, "depth.png"), depth_mm));
  depth_mm.convertTo(depth, CV_32F, 1e-3);  // both sides sample the millimetre depth
  std::string out;
  ASSERT_EQ(RunPython("rgb = cv2.cvtColor(cv2.imread('" + JoinPath(dir, "rgb.png") +
                          "'), cv2.COLOR_BGR2RGB)\n"
                          "depth = cv2.imread('" +
                          JoinPath(dir, "depth.png") +
                          "', -1).astype(np.float32) / 1000\n"
                          "j = T.color_jitter(rgb, 1.3, 0.7, 1.2)\n"
                          "m = T.mask_near_depth_edges(depth, 6)\n"
                          "cv2.imwrite('" +
                          JoinPath(dir, "masked.png") +
                          "', np.rint(m * 1000).astype(np.uint16))\n"
                          "cv2.imwrite('" +
                          JoinPath(dir, "jitter.png") +
                          "', cv2.cvtColor(j, cv2.COLOR_RGB2BGR))\n"
                          "rng = np.random.default_rng(1)\n"
                          "for method in ('orb', 'vo'):\n"
                          "    s = T.sample_sparse(depth, rgb, method, 300, rng)\n"
                          "    ys, xs = np.nonzero(s > 0)\n"
                          "    print(method, len(ys), ' '.join('%d' % (y * 320 + x) for y, x in "
                          "zip(ys, xs)))\n",
                      &out),
            0)
      << out;
  cv::Mat jitter = cv::imread(JoinPath(dir, "jitter.png"));
  ASSERT_FALSE(jitter.empty()) << out;
  cv::cvtColor(jitter, jitter, cv::COLOR_BGR2RGB);
  EXPECT_LE(cv::norm(jitter, train::ColorJitter(rgb, 1.3, 0.7, 1.2), cv::NORM_INF), 1.0);
  cv::Mat masked = cv::imread(JoinPath(dir, "masked.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(masked.type(), CV_16U) << out;
  masked.convertTo(masked, CV_32F, 1e-3);
  cv::Mat band = depth.clone();
  train::MaskNearDepthEdges(&band, 6);
  EXPECT_LT(cv::countNonZero(band), cv::countNonZero(depth) * 0.9) << "the band is not empty";
  EXPECT_LT(cv::norm(masked, band, cv::NORM_INF), 1e-3) << "the same pixels masked";

  std::istringstream lines(out);
  for (const std::string method : {"orb", "vo"}) {
    std::string name;
    size_t count = 0;
    lines >> name >> count;
    ASSERT_EQ(name, method) << out;
    std::set<int> theirs;
    for (size_t i = 0; i < count; ++i) {
      int index = 0;
      lines >> index;
      theirs.insert(index);
    }
    SamplerOptions sampler;
    sampler.method = method;
    sampler.num_samples = 300;
    const cv::Mat ours = SampleSparseDepth(depth, rgb, sampler, 5);
    size_t shared = 0, total = 0;
    for (int y = 0; y < ours.rows; ++y)
      for (int x = 0; x < ours.cols; ++x)
        if (ours.at<float>(y, x) > 0) {
          ++total;
          shared += theirs.count(y * 320 + x);
        }
    // Only the random tie-break among equal corner scores differs.
    EXPECT_EQ(count, total) << method;
    EXPECT_GT(double(shared), 0.9 * double(total)) << method << ": " << shared << " of " << total;
  }
}

// The script's losses are training's: the same numbers from the same
// prediction, target (holes included) and fills.
TEST(TrainGpuScript, LossesAreTrainings) {
  REQUIRE_PYTHON();
  const int n = 3, h = 2, w = 4;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> depth(0.5f, 6.f);
  torch::Tensor pred = torch::empty({n, 1, h, w}), target = torch::empty({n, 1, h, w});
  torch::Tensor fill_rmse = torch::empty({n}, torch::kFloat64);
  std::string lists[4];  // pred, target, bilateral, Delaunay: Python list items
  for (int i = 0; i < n; ++i) {
    train::Sample sample;
    sample.depth = cv::Mat(h, w, CV_32F);
    sample.prefilled = cv::Mat(h, w, CV_32FC4, cv::Scalar::all(0));
    for (int p = 0; p < h * w; ++p) {
      const float t = (p + i) % 3 == 0 ? 0.f : depth(rng);  // a third are holes
      const float values[4] = {depth(rng), t, depth(rng), depth(rng)};
      pred.view(-1)[i * h * w + p] = values[0];
      target.view(-1)[i * h * w + p] = t;
      sample.depth.at<float>(p / w, p % w) = t;
      sample.prefilled.at<cv::Vec4f>(p / w, p % w) = cv::Vec4f(values[2], values[3], 0, 0);
      for (int k = 0; k < 4; ++k) lists[k] += std::to_string(values[k]) + ",";
    }
    fill_rmse[i] = train::BetterFillRmse(sample);
  }
  const std::string view = "]).view(" + std::to_string(n) + ", 1, " + std::to_string(h) + ", " +
                           std::to_string(w) + ")\n";
  std::string code = "import torch\n";
  code += "pred = torch.tensor([" + lists[0] + view;
  code += "target = torch.tensor([" + lists[1] + view;
  code += "fills = torch.cat([torch.tensor([" + lists[2] + view;
  code += ", torch.tensor([" + lists[3] + view + "], 1)\n";
  code += "print('rmse %.7f' % T.loss_fn('rmse', pred, target).item())\n";
  code += "print('vs fill %.7f' % T.loss_fn('rmse_vs_fill', pred, target, fills).item())\n";
  std::string out;
  ASSERT_EQ(RunPython(code, &out), 0) << out;
  double rmse = 0, vs_fill = 0;
  ASSERT_EQ(std::sscanf(out.c_str(), "rmse %lf\nvs fill %lf", &rmse, &vs_fill), 2) << out;
  // to_string keeps 6 decimals: the script sees the values to 5e-7.
  EXPECT_NEAR(rmse, train::MaskedLoss("rmse", pred, target).item<double>(), 1e-5);
  EXPECT_NEAR(vs_fill, train::MaskedLoss("rmse_vs_fill", pred, target, fill_rmse).item<double>(),
              1e-5);
  EXPECT_GT(std::abs(vs_fill - rmse), 1e-3) << "the weights must matter here";
}

TrainConfig TinyRealAndSyntheticConfig() {
  TrainConfig c;
  c.model = ReadModelFile(ShippedModel()).spec;
  c.train_data = "synthetic, kitchen_sequence[0:8]";
  c.train_weights = "0.5, 0.5";
  c.data_root = testing::SharedDataDir();
  c.synthetic.num_scenes = 2;
  c.synthetic.views_per_scene = 2;
  c.sampler.method = "uniform+orb";
  c.sampler.num_samples = 50;
  c.sampler.num_samples_max = 400;
  c.loss = "rmse";
  c.batch_size = 2;
  c.num_threads = 1;
  c.seed = 4;
  return c;
}

// `s2d train --pack` then the script: a pack of rendered and real frames
// trains for a few steps into a model file the cnn backend loads.
TEST(TrainGpuScript, TrainsFromAPackIntoAModelTheCnnBackendLoads) {
  REQUIRE_PYTHON();
  const std::string dir = testing::MakeTempDir();
  PackOptions pack;
  pack.path = JoinPath(dir, "train.pack");
  pack.verbose = false;
  const PackReport report = WriteTrainingPack(TinyRealAndSyntheticConfig(), pack);
  EXPECT_EQ(report.frames, 12);
  EXPECT_EQ(report.sensor_frames, 8);

  std::string out;
  ASSERT_EQ(
      testing::RunShell(
          std::string(kPython) + " " + Script() + " inspect " + pack.path + " --draws 6", &out),
      0)
      << out;
  EXPECT_NE(out.find("12 frames (8 from sensors, 4 rendered)"), std::string::npos) << out;
  EXPECT_NE(out.find("stored 320x240"), std::string::npos) << out;
  EXPECT_NE(out.find("depth_prefill bilateral+delaunay+minmax"), std::string::npos) << out;
  // train_weights 0.5, 0.5 per part, not per packed frame (that would be 33 / 67 %).
  EXPECT_NE(out.find("part 0: 4 frames (rendered), 50.0 % of the draws"), std::string::npos) << out;
  EXPECT_NE(out.find("part 1: 8 frames (sensor), 50.0 % of the draws"), std::string::npos) << out;
  int draws = 0;
  for (size_t at = out.find("draw "); at != std::string::npos; at = out.find("draw ", at + 1)) {
    int k = 0, frame = 0, samples = 0;
    char kind[16] = {0}, method[16] = {0};
    ASSERT_EQ(std::sscanf(out.c_str() + at, "draw %d: frame %d (%15[a-z]), samples %d (%15[a-z])",
                          &k, &frame, kind, &samples, method),
              5)
        << out.substr(at, 120);
    EXPECT_TRUE(std::string(method) == "uniform" || std::string(method) == "orb") << method;
    EXPECT_GE(samples, 20) << out.substr(at, 120);  // 50..400 asked; uniform is Bernoulli
    EXPECT_LE(samples, 480) << out.substr(at, 120);
    ++draws;
  }
  EXPECT_EQ(draws, 6);

  const std::string run = JoinPath(dir, "run");
  ASSERT_EQ(testing::RunShell(
                std::string(kPython) + " " + Script() + " train " + pack.path + " -o " + run +
                    " --steps 2 --batch 2 --workers 0 --device cpu --init " + ShippedModel(),
                &out),
            0)
      << out;
  const std::string model = JoinPath(run, "model.s2dm");
  const ModelFile trained = ReadModelFile(model), shipped = ReadModelFile(ShippedModel());
  EXPECT_EQ(ModelSpecToText(trained.spec), ModelSpecToText(shipped.spec));
  ASSERT_EQ(trained.tensors.size(), shipped.tensors.size());
  size_t changed = 0;
  for (size_t i = 0; i < trained.tensors.size(); ++i)
    changed += trained.tensors[i].values != shipped.tensors[i].values;
  EXPECT_GT(changed, trained.tensors.size() / 2) << "two SGD steps change most tensors";

  DepthPredictorOptions options;
  options.model_path = model;
  auto cnn = DepthPredictor::Create(options);
  const cv::Mat rgb = KitchenRgb(450), depth = KitchenDepth(450);
  SamplerOptions sampler;
  sampler.num_samples = 200;
  const cv::Mat dense = cnn->PredictDepth(rgb, SampleSparseDepth(depth, rgb, sampler, 3));
  double lo = 0, hi = 0;
  cv::minMaxLoc(dense, &lo, &hi);
  EXPECT_GT(lo, 0.1);
  EXPECT_LT(hi, 10.0);

  // Resume continues the step count; --bf16 runs the GPU's path (bf16
  // autocast, channels-last tensors) on the CPU.
  ASSERT_EQ(
      testing::RunShell(std::string(kPython) + " " + Script() + " train " + pack.path + " -o " +
                            run + " --steps 3 --batch 2 --workers 0 --device cpu --bf16 --resume",
                        &out),
      0)
      << out;
  EXPECT_NE(out.find("resumed at step 2"), std::string::npos) << out;
  EXPECT_NE(out.find("3 steps of batch 2"), std::string::npos) << out;
}

// VO landmark sets go into the pack in metres, and the script's draws take
// them with the augmentation: each sample is the ground truth beside it.
TEST(TrainGpuScript, PacksVoLandmarksInMetres) {
  REQUIRE_PYTHON();
  const std::string dir = testing::MakeTempDir();
  TrainConfig c = TinyRealAndSyntheticConfig();
  c.train_data = "kitchen_sequence[0:10]";
  c.train_weights.clear();
  c.landmark_samples = "kitchen_sequence[0:10]=" + testing::WriteKitchenKeyframes(dir, 0, 10);
  c.landmark_samples_share = 1;
  PackOptions pack;
  pack.path = JoinPath(dir, "landmarks.pack");
  pack.verbose = false;
  pack.max_frames = 6;
  const PackReport report = WriteTrainingPack(c, pack);
  EXPECT_EQ(report.frames, 6);
  EXPECT_EQ(report.landmark_sets, 6);
  std::string out;
  ASSERT_EQ(
      testing::RunShell(
          std::string(kPython) + " " + Script() + " inspect " + pack.path + " --draws 5", &out),
      0)
      << out;
  int draws = 0;
  for (size_t at = out.find("draw "); at != std::string::npos; at = out.find("draw ", at + 1)) {
    const std::string line = out.substr(at, out.find('\n', at) - at);
    EXPECT_NE(line.find("(landmarks)"), std::string::npos) << line;
    const size_t e = line.find("sample error median ");
    ASSERT_NE(e, std::string::npos) << line;
    // The 1.25 scale error taken out; what is left is nearest-pixel
    // interpolation on a crop 1/2 the packed frame's width (several landmarks a pixel).
    EXPECT_LT(std::stod(line.substr(e + 20)), 0.02) << line;
    ++draws;
  }
  EXPECT_EQ(draws, 5);
}

// Bad input: a truncated pack is an error naming the file, and --pack
// refuses a bad JPEG quality before any work.
TEST(TrainGpuScript, TruncatedPackIsAClearError) {
  REQUIRE_PYTHON();
  const std::string dir = testing::MakeTempDir();
  TrainConfig c = TinyRealAndSyntheticConfig();
  c.train_data = "synthetic";
  c.train_weights.clear();
  PackOptions pack;
  pack.path = JoinPath(dir, "whole.pack");
  pack.verbose = false;
  WriteTrainingPack(c, pack);
  const std::string bytes = ReadTextFile(pack.path);
  const std::string cut = JoinPath(dir, "cut.pack");
  AtomicWriteText(cut, bytes.substr(0, bytes.size() / 2));
  std::string out;
  EXPECT_NE(testing::RunShell(std::string(kPython) + " " + Script() + " inspect " + cut, &out), 0);
  EXPECT_NE(out.find(cut + ": truncated"), std::string::npos) << out;
  pack.jpeg_quality = 30;
  EXPECT_THROW(WriteTrainingPack(c, pack), Error);
}

}  // namespace
}  // namespace s2d
