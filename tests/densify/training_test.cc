// Training and evaluation: losses, augmentation alignment, over-fitting one
// batch, exact resume, and the evaluation table against ComputeDepthMetrics.
#define S2D_TRAINING_WITH_TORCH
#include "s2d/densify/training.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

#include "augmentation.h"
#include "kitchen_keyframes.h"
#include "network.h"
#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/metrics.h"
#include "s2d/core/plot.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/evaluation.h"
#include "s2d/densify/model_file.h"
#include "s2d/vo/keyframes_file.h"
#include "testing/testing.h"
#include "training_data.h"
#include "training_internal.h"

namespace s2d {
namespace {

ModelSpec TinySpec(const std::string& modality = "rgbd") {
  ModelSpec spec;
  spec.modality = modality;
  spec.encoder_layers = 18;
  spec.decoder = "upproj";
  spec.input_height = spec.output_height = 64;
  spec.input_width = spec.output_width = 80;
  spec.resize_height = 64;
  return spec;
}

TrainConfig TinyConfig() {
  TrainConfig c;
  c.model = TinySpec();
  c.sampler.num_samples = 50;
  c.synthetic.num_scenes = 1;
  c.synthetic.views_per_scene = 4;
  c.synthetic.render_width = 96;
  c.synthetic.render_height = 72;
  c.val_data = "synthetic:4242:2";
  c.batch_size = 2;
  c.epochs = 2;
  c.iterations_per_epoch = 3;
  c.checkpoint_every_iterations = 2;
  c.num_threads = 1;  // tests run beside others on 2 cores
  c.seed = 3;
  return c;
}

TEST(TrainingLoss, RmseIsTheMeanOfPerImageRmse) {
  // Image 0: errors 3 and 4 on two valid pixels (RMSE sqrt(12.5)); image 1:
  // error 1 on one valid pixel (RMSE 1); image 2: no valid pixel, left out.
  // Pooled over pixels the result would be sqrt(26 / 3) instead.
  const torch::Tensor target =
      torch::tensor({1.f, 1.f, 0.f, 2.f, 0.f, 0.f, 0.f, 0.f, 0.f}).view({3, 1, 1, 3});
  const torch::Tensor pred =
      torch::tensor({4.f, 5.f, 7.f, 3.f, 8.f, 8.f, 1.f, 1.f, 1.f}).view({3, 1, 1, 3});
  torch::Tensor p = pred.clone().set_requires_grad(true);
  torch::Tensor loss = train::MaskedLoss("rmse", p, target);
  EXPECT_NEAR(loss.item<double>(), (std::sqrt(12.5) + 1.0) / 2.0, 1e-6);
  loss.backward();
  // d/dp of RMSE_i / 2 at a valid pixel: e / (2 * n_i * RMSE_i); 0 elsewhere.
  const torch::Tensor g = p.grad().flatten();
  EXPECT_NEAR(g[0].item<double>(), 3.0 / (2 * 2 * std::sqrt(12.5)), 1e-6);
  EXPECT_NEAR(g[3].item<double>(), 1.0 / (2 * 1 * 1.0), 1e-6);
  EXPECT_EQ(g[2].item<double>(), 0);
  EXPECT_EQ(g.slice(0, 6, 9).abs().sum().item<double>(), 0);
}

TEST(TrainingLoss, RmseVsFillWeighsEachImageByItsFill) {
  // The images of RmseIsTheMeanOfPerImageRmse (RMSE sqrt(12.5), 1, none) with
  // fill RMSEs 4, 0.5 and 9: weights 1/4 and 2 (image 2 has no valid pixel),
  // so image 1, whose fill is already good, counts eight times image 0.
  const torch::Tensor target =
      torch::tensor({1.f, 1.f, 0.f, 2.f, 0.f, 0.f, 0.f, 0.f, 0.f}).view({3, 1, 1, 3});
  const torch::Tensor pred =
      torch::tensor({4.f, 5.f, 7.f, 3.f, 8.f, 8.f, 1.f, 1.f, 1.f}).view({3, 1, 1, 3});
  const torch::Tensor fill_rmse = torch::tensor({4.0, 0.5, 9.0}, torch::kFloat64);
  const double expected = (std::sqrt(12.5) / 4 + 1.0 * 2) / (0.25 + 2);
  EXPECT_NEAR(train::MaskedLoss("rmse_vs_fill", pred, target, fill_rmse).item<double>(), expected,
              1e-6);
  // Equal fills: the plain mean of per-image RMSE.
  EXPECT_NEAR(train::MaskedLoss("rmse_vs_fill", pred, target, torch::ones({3})).item<double>(),
              train::MaskedLoss("rmse", pred, target).item<double>(), 1e-6);
  EXPECT_THROW(train::MaskedLoss("rmse_vs_fill", pred, target), Error);
}

TEST(TrainingLoss, BetterFillRmseTakesTheBetterOfBilateralAndDelaunay) {
  train::Sample s;
  s.depth = (cv::Mat_<float>(1, 4) << 2, 2, 0, 2);  // pixel 2: a hole, not counted
  // Channels: bilateral errors 1, 1, -, 1 (RMSE 1); Delaunay 0, 0, -, 2 (RMSE
  // sqrt(4 / 3)); the window min and max are ignored.
  s.prefilled = cv::Mat(1, 4, CV_32FC4);
  const float fills[4][4] = {{3, 2, 0, 9}, {3, 2, 0, 9}, {7, 7, 0, 9}, {3, 4, 0, 9}};
  for (int x = 0; x < 4; ++x)
    s.prefilled.at<cv::Vec4f>(0, x) = cv::Vec4f(fills[x][0], fills[x][1], fills[x][2], fills[x][3]);
  EXPECT_NEAR(train::BetterFillRmse(s), 1.0, 1e-9);
  s.prefilled.at<cv::Vec4f>(0, 3)[0] = 5;  // bilateral RMSE sqrt(11 / 3): Delaunay is better
  EXPECT_NEAR(train::BetterFillRmse(s), std::sqrt(4.0 / 3), 1e-9);
  s.depth.setTo(0);
  EXPECT_EQ(train::BetterFillRmse(s), 0);
  s.prefilled = cv::Mat(1, 4, CV_32F, cv::Scalar(2));  // one channel: not the gated fills
  EXPECT_THROW(train::BetterFillRmse(s), Error);
}

TEST(TrainingLoss, MatchesHandComputedValues) {
  // Errors on valid pixels: 1, -2, 0.5, 4 (target 0 = invalid, ignored).
  const torch::Tensor target = torch::tensor({1.f, 2.f, 3.f, 0.f, 5.f, 0.f}).view({1, 1, 2, 3});
  const torch::Tensor pred = torch::tensor({2.f, 0.f, 3.5f, 9.f, 9.f, -7.f}).view({1, 1, 2, 3});
  const double l1 = (1 + 2 + 0.5 + 4) / 4.0;
  const double l2 = (1 + 4 + 0.25 + 16) / 4.0;
  // berHu: c = 0.2 * 4 = 0.8; |e| <= c -> |e|, else (e^2 + c^2) / (2c).
  const double c = 0.8;
  const auto berhu = [c](double e) { return e <= c ? e : (e * e + c * c) / (2 * c); };
  const double bh = (berhu(1) + berhu(2) + berhu(0.5) + berhu(4)) / 4.0;
  EXPECT_NEAR(train::MaskedLoss("l1", pred, target).item<double>(), l1, 1e-6);
  EXPECT_NEAR(train::MaskedLoss("l2", pred, target).item<double>(), l2, 1e-6);
  EXPECT_NEAR(train::MaskedLoss("berhu", pred, target).item<double>(), bh, 1e-6);
  EXPECT_NEAR(train::MaskedLoss("rmse", pred, target).item<double>(), std::sqrt(l2), 1e-6);
  EXPECT_THROW(train::MaskedLoss("l3", pred, target), Error);
  // No valid pixel: zero loss, still differentiable.
  torch::Tensor p = pred.clone().set_requires_grad(true);
  torch::Tensor loss = train::MaskedLoss("l1", p, torch::zeros_like(target));
  EXPECT_EQ(loss.item<double>(), 0);
  loss.backward();
  EXPECT_EQ(p.grad().abs().sum().item<double>(), 0);
}

// A frame with a bright square on a dark background whose depth differs from
// the background's: after any augmentation the square must be in the same
// place in RGB and depth.
void SquareFrame(cv::Mat* rgb, cv::Mat* depth) {
  *rgb = cv::Mat(240, 320, CV_8UC3, cv::Scalar(20, 20, 20));
  *depth = cv::Mat(240, 320, CV_32F, cv::Scalar(5.0f));
  const cv::Rect square(180, 60, 70, 50);
  (*rgb)(square).setTo(cv::Scalar(230, 230, 230));
  (*depth)(square).setTo(2.0f);
  (*depth)(cv::Rect(0, 0, 20, 20)).setTo(0.0f);  // a hole
  depth->at<float>(200, 40) = 3.25f;               // a lone value
}

TEST(Augmentation, RgbAndDepthStayAlignedAndDepthKeepsOriginalValues) {
  cv::Mat rgb, depth;
  SquareFrame(&rgb, &depth);
  const std::set<float> original = {0.0f, 2.0f, 3.25f, 5.0f};
  AugmentConfig config;
  std::mt19937_64 rng(11);
  int flips = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE(trial);
    train::AugmentParams p = train::DrawAugmentParams(config, rng);
    if (trial == 0) p.rotation_deg = 5, p.scale = 1.5, p.flip = true;  // the extremes
    flips += p.flip;
    EXPECT_GE(p.scale, 1.0);
    EXPECT_LE(p.scale, 1.5);
    EXPECT_LE(std::abs(p.rotation_deg), 5.0);
    EXPECT_GE(p.brightness, 0.6);
    EXPECT_LE(p.saturation, 1.4);
    cv::Mat rgb_out, depth_out;
    train::AugmentAndCrop(rgb, depth, p, 240, {304, 228}, &rgb_out, &depth_out);
    ASSERT_EQ(rgb_out.size(), cv::Size(304, 228));
    ASSERT_EQ(depth_out.size(), cv::Size(304, 228));
    // Nearest: every depth value is an original value divided by s.
    for (int r = 0; r < depth_out.rows; ++r)
      for (int c = 0; c < depth_out.cols; ++c) {
        const float d = depth_out.at<float>(r, c);
        bool found = false;
        for (float o : original) found |= std::abs(d - o / p.scale) < 1e-5;
        ASSERT_TRUE(found) << d << " at " << r << "," << c;
      }
    // The square: depth 2 / s in depth, bright in RGB (jitter keeps it brighter
    // than the background); the two masks must coincide.
    cv::Mat grey;
    cv::cvtColor(rgb_out, grey, cv::COLOR_RGB2GRAY);
    const cv::Mat background_grey = grey.clone();
    double lo, hi;
    cv::minMaxLoc(grey, &lo, &hi);
    const cv::Mat rgb_mask = grey > (lo + hi) / 2;
    cv::Mat depth_mask;
    cv::inRange(depth_out, 2.0 / p.scale - 1e-4, 2.0 / p.scale + 1e-4, depth_mask);
    const double inter = cv::countNonZero(rgb_mask & depth_mask);
    const double uni = cv::countNonZero(rgb_mask | depth_mask);
    ASSERT_GT(uni, 1000);
    EXPECT_GT(inter / uni, 0.95);
    // The square's centre moves where AugmentTransform says.
    const cv::Matx23d m = train::AugmentTransform({320, 240}, p, 240, {304, 228});
    const cv::Point2d centre_in(214.5, 84.5);
    const cv::Point2d expected(m(0, 0) * centre_in.x + m(0, 1) * centre_in.y + m(0, 2),
                               m(1, 0) * centre_in.x + m(1, 1) * centre_in.y + m(1, 2));
    const cv::Moments mo = cv::moments(depth_mask, true);
    EXPECT_NEAR(mo.m10 / mo.m00, expected.x, 1.5);
    EXPECT_NEAR(mo.m01 / mo.m00, expected.y, 1.5);
  }
  EXPECT_GT(flips, 0);
  EXPECT_LT(flips, 12);
}

TEST(Augmentation, IdentityIsResizeAndCentreCrop) {
  cv::Mat rgb, depth;
  SquareFrame(&rgb, &depth);
  cv::Mat rgb_out, depth_out;
  train::AugmentAndCrop(rgb, depth, {}, 240, {304, 228}, &rgb_out, &depth_out);
  // 320x240 at height 240: a pure crop at (8, 6).
  EXPECT_EQ(cv::norm(depth_out, depth(cv::Rect(8, 6, 304, 228)), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(rgb_out, rgb(cv::Rect(8, 6, 304, 228)), cv::NORM_INF), 0);
  EXPECT_THROW(train::AugmentAndCrop(rgb, depth, {}, 200, {304, 228}, &rgb_out, &depth_out),
               Error);
}

TEST(Augmentation, ColorJitterFactors) {
  cv::Mat rgb(4, 4, CV_8UC3, cv::Scalar(100, 50, 150));
  EXPECT_EQ(train::ColorJitter(rgb, 1, 1, 1).at<cv::Vec3b>(0, 0), cv::Vec3b(100, 50, 150));
  EXPECT_EQ(train::ColorJitter(rgb, 2, 1, 1).at<cv::Vec3b>(0, 0), cv::Vec3b(200, 100, 255));
  // Saturation 0: grey.
  const cv::Vec3b g = train::ColorJitter(rgb, 1, 1, 0).at<cv::Vec3b>(0, 0);
  EXPECT_NEAR(g[0], g[1], 1);
  EXPECT_NEAR(g[1], g[2], 1);
}

TEST(Training, LossFallsWhenOverfittingOneBatch) {
  torch::manual_seed(5);
  torch::set_num_threads(1);
  const ModelSpec spec = TinySpec();
  net::SparseToDenseNet net(spec);
  net->train();
  // A batch of two smooth depth ramps with samples.
  std::vector<torch::Tensor> xs;
  std::vector<torch::Tensor> ts;
  for (int b = 0; b < 2; ++b) {
    cv::Mat depth(64, 80, CV_32F), rgb(64, 80, CV_8UC3);
    for (int r = 0; r < 64; ++r)
      for (int c = 0; c < 80; ++c) {
        depth.at<float>(r, c) = 1.0f + 0.03f * (b ? r : c);
        rgb.at<cv::Vec3b>(r, c) = cv::Vec3b(3 * c, 3 * r, 100 * b);
      }
    const cv::Mat sparse = SampleSparseDepth(depth, rgb, SamplerOptions{}, 9 + b);
    xs.push_back(net::MakeInputTensor(spec, rgb, sparse));
    ts.push_back(torch::from_blob(depth.data, {1, 1, 64, 80}).clone());
  }
  const torch::Tensor x = torch::cat(xs), target = torch::cat(ts);
  // The best constant prediction (the median) bounds what a net that learned
  // nothing spatial can reach; over-fitting must get well below it.
  const double constant_l1 = (target - target.median()).abs().mean().item<double>();
  torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(0.01).momentum(0.9));
  double first = 0, last = 0;
  for (int it = 0; it < 40; ++it) {
    torch::Tensor loss = train::MaskedLoss("l1", net->forward(x), target);
    opt.zero_grad();
    loss.backward();
    opt.step();
    if (it == 0) first = loss.item<double>();
    last = loss.item<double>();
  }
  EXPECT_LT(last, 0.5 * first) << "first " << first << " last " << last;
  EXPECT_LT(last, 0.5 * constant_l1) << "constant " << constant_l1 << " last " << last;
  std::printf("overfit: first %.4f last %.4f best constant %.4f\n", first, last, constant_l1);
}

TEST(Training, BatchLoaderIsDeterministicAcrossThreadCounts) {
  TrainConfig c = TinyConfig();
  const auto source = train::MakeTrainSource(c, false);
  train::BatchLoader one(*source, c, 5, 1, 2);
  train::BatchLoader two(*source, c, 5, 2, 3);
  for (int k = 0; k < 3; ++k) {
    const train::Batch a = one.Next(), b = two.Next();
    ASSERT_EQ(a.index, 5 + k);
    ASSERT_EQ(b.index, 5 + k);
    for (int i = 0; i < c.batch_size; ++i) {
      EXPECT_EQ(cv::norm(a.samples[i].depth, b.samples[i].depth, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(a.samples[i].sparse, b.samples[i].sparse, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(a.samples[i].rgb, b.samples[i].rgb, cv::NORM_INF), 0);
      EXPECT_GT(CountSamples(a.samples[i].sparse), 10);
    }
  }
}

// Real frames beside synthetic ones: a frame range keeps the test frames out
// (kitchen 0-349 train, 400-499 test), the weights set the mix, and the loss
// masks (depth 0) survive augmentation: no sample and no target on a hole.
// The same config with another sensor_edge_margin_px.
TrainConfig WithEdgeMargin(TrainConfig c, int sensor_edge_margin_px) {
  c.sensor_edge_margin_px = sensor_edge_margin_px;
  return c;
}

// A step in depth and a hole: the band covers both, the rest keeps its depth.
TEST(Training, MaskNearDepthEdgesClearsTheBandAtStepsAndHoles) {
  cv::Mat depth(40, 60, CV_32F, cv::Scalar(2.0));
  depth.colRange(30, 60).setTo(3.0);         // a 50 % jump at x = 29 | 30
  depth(cv::Rect(5, 30, 4, 4)).setTo(0);     // a hole
  depth(cv::Rect(5, 5, 10, 10)).setTo(2.1);  // a 5 % step: a slope, not an edge
  cv::Mat masked = depth.clone();
  train::MaskNearDepthEdges(&masked, 3);
  EXPECT_EQ(masked.at<float>(20, 26), 0);  // within 3 px of the step
  EXPECT_EQ(masked.at<float>(20, 33), 0);
  EXPECT_EQ(masked.at<float>(20, 25), 2.f);  // 4 px away
  EXPECT_EQ(masked.at<float>(20, 34), 3.f);
  EXPECT_EQ(masked.at<float>(31, 11), 0);  // 3 px right of the hole
  EXPECT_EQ(masked.at<float>(31, 13), 2.f);
  EXPECT_EQ(masked.at<float>(10, 10), 2.1f);  // the small step is kept
  EXPECT_EQ(cv::countNonZero((masked != depth) & (masked != 0)), 0);
}

TEST(Training, RealFramesFromARangeMixWithSyntheticByWeight) {
  TrainConfig c = TinyConfig();
  c.data_root = testing::SharedDataDir();
  c.train_data = "synthetic, kitchen_sequence[0:350]";
  c.train_weights = "1, 3";
  const auto source = train::MakeTrainSource(c, false);
  const size_t synthetic = 4;
  ASSERT_EQ(source->size(), synthetic + 350);
  // The last training frame is kitchen frame 349; frame 350 is not reachable.
  const auto kitchen = OpenSequence(testing::SharedData("kitchen_sequence"));
  cv::Mat rgb, depth;
  source->Get(synthetic + 349, &rgb, &depth);
  EXPECT_EQ(cv::norm(depth, kitchen->Frame(349).depth, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(depth, kitchen->Frame(350).depth, cv::NORM_INF), 0);
  // Weights 1 : 3 -> three quarters of the draws are real frames.
  int real = 0;
  for (uint64_t k = 0; k < 4000; ++k) real += source->Pick(train::MixSeed(7, k)) >= synthetic;
  EXPECT_NEAR(real / 4000.0, 0.75, 0.03);
  // A real sample: holes stay holes (the masked loss skips them), samples only on depth.
  c.train_weights = "0, 1";
  const auto only_real = train::MakeTrainSource(c, false);
  int holes = 0;
  for (int64_t k = 0; k < 4; ++k) {
    const train::Sample s = train::MakeTrainSample(*only_real, c, k);
    holes += cv::countNonZero(s.depth == 0);
    ASSERT_EQ(cv::countNonZero((s.sparse > 0) & (s.depth == 0)), 0);
    EXPECT_GT(CountSamples(s.sparse), 10);
  }
  EXPECT_GT(holes, 0);  // Kinect depth has holes, and they reached the sample
  // sensor_edge_margin_px: real frames lose the band at depth edges and holes
  // from the loss, and keep their samples; synthetic frames keep everything.
  c.sensor_edge_margin_px = 4;
  for (int64_t k = 0; k < 4; ++k) {
    const train::Sample plain = train::MakeTrainSample(*only_real, WithEdgeMargin(c, 0), k);
    const train::Sample banded = train::MakeTrainSample(*only_real, c, k);
    EXPECT_EQ(cv::norm(plain.sparse, banded.sparse, cv::NORM_INF), 0);
    EXPECT_GT(cv::countNonZero(banded.depth == 0), cv::countNonZero(plain.depth == 0));
    EXPECT_EQ(cv::countNonZero((banded.depth != plain.depth) & (banded.depth != 0)), 0);
  }
  c.train_weights = "1, 0";
  const auto only_synthetic = train::MakeTrainSource(c, false);
  EXPECT_FALSE(only_synthetic->IsSensorFrame(0));
  EXPECT_TRUE(only_real->IsSensorFrame(synthetic));
  EXPECT_EQ(cv::norm(train::MakeTrainSample(*only_synthetic, c, 1).depth,
                     train::MakeTrainSample(*only_synthetic, WithEdgeMargin(c, 0), 1).depth,
                     cv::NORM_INF),
            0);
  c.sensor_edge_margin_px = 0;
  c.train_weights = "1";
  EXPECT_THROW(train::MakeTrainSource(c, false), Error);
  c.train_weights = "1, -2";
  EXPECT_THROW(train::MakeTrainSource(c, false), Error);
}

// register_depth / sequence_camera open an entry as s2d vo --register-depth
// --camera opens it: the depth the net learns from is the colour camera's.
TEST(Training, UnregisteredDepthIsProjectedIntoTheColourCameraOfItsEntry) {
  TrainConfig c = TinyConfig();
  c.data_root = testing::SharedDataDir();
  c.train_data = "kitchen_sequence[0:20], kitchen_sequence[20:30]";
  c.val_data = "kitchen_sequence[40:42]";
  c.register_depth =
      "kitchen_sequence[0:20]=585,585,320,240,0.03,0,0; "
      "kitchen_sequence[40:42]=585,585,320,240,0.03,0,0";
  c.sequence_camera = "kitchen_sequence[0:20]=526.5,526.5,322,238";
  const auto source = train::MakeTrainSource(c, false);
  ASSERT_EQ(source->size(), 30u);
  SequenceOptions registered;
  registered.camera = ParseCamera("526.5,526.5,322,238");
  registered.depth_registration = ParseDepthRegistration("585,585,320,240,0.03,0,0");
  const std::string kitchen = testing::SharedData("kitchen_sequence");
  const auto expected = OpenSequence(kitchen + "[0:20]", registered);
  const auto as_given = OpenSequence(kitchen);
  cv::Mat rgb, depth;
  source->Get(5, &rgb, &depth);
  EXPECT_EQ(cv::norm(depth, expected->Frame(5).depth, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(depth, as_given->Frame(5).depth, cv::NORM_INF), 0.1);
  source->Get(20 + 3, &rgb, &depth);  // the second entry is not named: as given
  EXPECT_EQ(cv::norm(depth, as_given->Frame(23).depth, cv::NORM_INF), 0);
  const auto options = train::SequenceOptionsByEntry(c);
  ASSERT_EQ(options.count("kitchen_sequence[40:42]"), 1u);
  EXPECT_TRUE(options.at("kitchen_sequence[40:42]").depth_registration.has_value());
  EXPECT_FALSE(options.at("kitchen_sequence[40:42]").camera.has_value());
  EXPECT_EQ(options.count("kitchen_sequence[20:30]"), 0u);

  for (const char* bad : {"kitchen_sequence=585,585,320,240,0.03,0,0",  // not an entry
                          "kitchen_sequence[0:20]=585,585,320,240,0.03,0",
                          "kitchen_sequence[0:20]=585,585,320,240,0.03,0,x",
                          "585,585,320,240,0.03,0,0", "synthetic=585,585,320,240,0.03,0,0"}) {
    TrainConfig b = c;
    b.register_depth = bad;
    if (std::string(bad).rfind("synthetic", 0) == 0) b.train_data += ", synthetic";
    try {
      train::MakeTrainSource(b, false);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("train.register_depth"), std::string::npos) << e.what();
    }
  }
  c.sequence_camera = "kitchen_sequence[0:20]=0,526.5,322,238";
  EXPECT_THROW(train::SequenceOptionsByEntry(c), Error);
}

// A VO keyframe's landmarks at 0.8 of a 2 m wall: the median ratio takes them
// to 2 m; two kilometres-away ones (nearly parallel rays) are dropped, as the
// app drops samples beyond mapping.max_depth_m, and do not move the ratio.
TEST(Training, LandmarkSamplesInMetresDropTheFarOnes) {
  const cv::Mat wall(48, 64, CV_32F, cv::Scalar(2.0f));
  train::LandmarkSamples samples;
  for (int i = 0; i < 20; ++i) samples.push_back({3.0f * i, 2.0f * i, 1.6f});
  samples.push_back({10, 10, 3000});
  samples.push_back({20, 30, 900});
  const std::optional<train::LandmarkSamples> metric =
      train::LandmarkSamplesInMetres(samples, wall, 10);
  ASSERT_TRUE(metric.has_value());
  ASSERT_EQ(metric->size(), 20u);
  for (const train::LandmarkSample& l : *metric) EXPECT_NEAR(l.z, 2.0, 1e-5);
  const cv::Mat sparse = train::WarpLandmarkSamples(samples, wall, cv::Matx23d(1, 0, 0, 0, 1, 0),
                                                    wall.size(), 1.0, 10);
  double far = 0;
  cv::minMaxLoc(sparse, nullptr, &far);
  EXPECT_NEAR(far, 2.0, 1e-5);
  EXPECT_EQ(cv::countNonZero(sparse), 20);
  // Fewer than 10 under ground truth: no ratio, no samples.
  const train::LandmarkSamples few(samples.begin(), samples.begin() + 9);
  EXPECT_FALSE(train::LandmarkSamplesInMetres(few, wall, 10).has_value());
  EXPECT_TRUE(
      train::WarpLandmarkSamples(few, wall, cv::Matx23d(1, 0, 0, 0, 1, 0), wall.size(), 1.0, 10)
          .empty());
}

// landmark_samples_depth: ground_truth keeps the landmarks' pixels and gives
// each the depth under it: a sloped wall, landmarks at a wrong 0.8 of it with
// noise, one over a hole (dropped).
TEST(Training, LandmarkPixelsCanTakeTheGroundTruthDepth) {
  cv::Mat slope(48, 64, CV_32F);
  for (int y = 0; y < slope.rows; ++y)
    for (int x = 0; x < slope.cols; ++x) slope.at<float>(y, x) = 1.0f + 0.05f * x;
  slope.at<float>(40, 10) = 0;  // a hole, off the landmarks' diagonal
  train::LandmarkSamples samples;
  for (int i = 0; i < 20; ++i)
    samples.push_back({3.0f * i, 2.0f * i, 0.8f * (1.0f + 0.15f * i) * (i % 2 ? 1.1f : 0.9f)});
  samples.push_back({10, 40, 2.0f});
  const std::optional<train::LandmarkSamples> truth =
      train::LandmarkSamplesInMetres(samples, slope, 10, /*ground_truth_depth=*/true);
  ASSERT_TRUE(truth.has_value());
  ASSERT_EQ(truth->size(), 20u);
  for (const train::LandmarkSample& l : *truth)
    EXPECT_FLOAT_EQ(l.z, slope.at<float>(static_cast<int>(l.v), static_cast<int>(l.u)));
  // The VO's depth, for contrast, keeps its noise: 10 % off either way.
  const std::optional<train::LandmarkSamples> vo =
      train::LandmarkSamplesInMetres(samples, slope, 10);
  ASSERT_TRUE(vo.has_value());
  EXPECT_EQ(vo->size(), 21u);
  EXPECT_GT(std::abs((*vo)[1].z / slope.at<float>(2, 3) - 1), 0.05);
  const cv::Mat sparse = train::WarpLandmarkSamples(samples, slope, cv::Matx23d(1, 0, 0, 0, 1, 0),
                                                    slope.size(), 2.0, 10, true);
  EXPECT_EQ(cv::countNonZero(sparse), 20);
  EXPECT_FLOAT_EQ(sparse.at<float>(38, 57), slope.at<float>(38, 57) / 2);  // depth / scale
  TrainConfig c = TinyConfig();
  c.landmark_samples_depth = "truth";
  EXPECT_THROW(c.Check(), Error);
}

TEST(Training, VoKeyframesGiveTheirLandmarksAsSamples) {
  TrainConfig c = TinyConfig();
  c.data_root = testing::SharedDataDir();
  c.train_data = "kitchen_sequence[0:20]";
  c.landmark_samples =
      "kitchen_sequence[0:20]=" + testing::WriteKitchenKeyframes(testing::MakeTempDir(), 0, 20);
  c.landmark_samples_share = 1;
  c.Check();
  const auto source = train::MakeTrainSource(c, false);
  ASSERT_NE(source->Landmarks(7), nullptr);
  EXPECT_EQ(source->Landmarks(7)->size(), 1u);
  for (int64_t k = 0; k < 6; ++k) {
    const train::Sample s = train::MakeTrainSample(*source, c, k);
    // The landmarks moved with the augmentation (the crop is 1/7.5 of the
    // frame, so several share a pixel) and the VO's 1.25 was taken out: each
    // sample is the augmented ground truth beside it.
    std::vector<double> relative;
    for (int y = 0; y < s.sparse.rows; ++y)
      for (int x = 0; x < s.sparse.cols; ++x) {
        const float z = s.sparse.at<float>(y, x), g = s.depth.at<float>(y, x);
        if (z > 0 && g > 0) relative.push_back(std::abs(z - g) / g);
      }
    ASSERT_GT(relative.size(), 40u) << "sample " << k;
    std::sort(relative.begin(), relative.end());
    EXPECT_LT(relative[relative.size() / 2], 0.02) << "sample " << k;
    EXPECT_LT(relative[relative.size() * 9 / 10], 0.10) << "sample " << k;
  }
  // Share 0: the sampler's samples (50 uniform), the same as without landmarks.
  TrainConfig none = c;
  none.landmark_samples_share = 0;
  TrainConfig plain = c;
  plain.landmark_samples.clear();
  plain.landmark_samples_share = 0;
  const auto plain_source = train::MakeTrainSource(plain, false);
  EXPECT_EQ(cv::norm(train::MakeTrainSample(*source, none, 2).sparse,
                     train::MakeTrainSample(*plain_source, plain, 2).sparse, cv::NORM_INF),
            0);
  // Bad input: an entry that is not in train_data, a frame past the entry's
  // end, a malformed file, a share without files.
  TrainConfig bad = c;
  bad.landmark_samples =
      "kitchen_sequence=" + testing::WriteKitchenKeyframes(testing::MakeTempDir(), 0, 2);
  EXPECT_THROW(train::MakeTrainSource(bad, false), Error);
  bad.landmark_samples =
      "kitchen_sequence[0:20]=" + testing::WriteKitchenKeyframes(testing::MakeTempDir(), 19, 2);
  EXPECT_THROW(train::MakeTrainSource(bad, false), Error);
  const std::string broken = JoinPath(testing::MakeTempDir(), "keyframes.txt");
  AtomicWriteText(broken, "KF 3 0.1 0 0 0 0 0 0 1 2\n7 10 10 0 0 1\n");
  bad.landmark_samples = "kitchen_sequence[0:20]=" + broken;
  EXPECT_THROW(train::MakeTrainSource(bad, false), Error);
  bad.landmark_samples.clear();
  EXPECT_THROW(bad.Check(), Error);
}

// The loader threads compute the pre-filled depth channel, so the training
// thread does not; it is exactly the fill MakeInputTensor would compute.
TEST(Training, BatchLoaderPrefillsTheDepthChannel) {
  for (const std::string prefill :
       {"bilateral", "bilateral+delaunay", "bilateral+delaunay+minmax"}) {
    TrainConfig c = TinyConfig();
    c.model.depth_prefill = prefill;
    c.model.predict_residual = true;
    const auto source = train::MakeTrainSource(c, false);
    train::BatchLoader loader(*source, c, 0, 2, 2);
    const train::Batch batch = loader.Next();
    const int channels = c.model.DepthChannels();
    for (const train::Sample& s : batch.samples) {
      ASSERT_EQ(s.prefilled.type(), CV_32FC(channels)) << prefill;
      const cv::Mat expected = net::PrefillDepth(c.model, s.rgb, s.sparse);
      EXPECT_EQ(cv::norm(s.prefilled, expected, cv::NORM_INF), 0) << prefill;
      EXPECT_GT(cv::countNonZero(s.prefilled.reshape(1) > 0),
                10 * channels * CountSamples(s.sparse))  // dense
          << prefill;
    }
  }
}

TEST(Training, RmseVsFillTrainsOnTheGatedFillsOnly) {
  TrainConfig c = TinyConfig();
  c.loss = "rmse_vs_fill";
  EXPECT_THROW(c.Check(), Error);  // no pre-fill: no baseline to weigh by
  c.model.depth_prefill = "bilateral+delaunay";
  c.model.predict_residual = true;
  c.Check();
  c.epochs = 1;
  TrainOptions quiet;
  quiet.quiet = true;
  quiet.output_dir = testing::MakeTempDir();
  const TrainReport report = RunTraining(c, quiet);
  ASSERT_TRUE(report.finished);
  ASSERT_EQ(report.iteration_losses.size(), 3u);
  for (double loss : report.iteration_losses) EXPECT_TRUE(std::isfinite(loss) && loss > 0);
}

TEST(Training, ResumeGivesTheSameRunAsNoInterruption) {
  const TrainConfig c = TinyConfig();  // 2 epochs x 3 iterations
  TrainOptions whole;
  whole.output_dir = testing::MakeTempDir() + "/whole";
  whole.quiet = true;
  const TrainReport a = RunTraining(c, whole);
  ASSERT_TRUE(a.finished);
  ASSERT_EQ(a.iteration_losses.size(), 6u);
  ASSERT_EQ(a.epochs.size(), 2u);
  ASSERT_TRUE(a.epochs[1].validation);
  EXPECT_GT(a.epochs[1].validation->rmse, 0);

  TrainOptions part;
  part.output_dir = testing::MakeTempDir() + "/part";
  part.quiet = true;
  part.max_iterations = 4;  // stops inside epoch 2, checkpoint written on stop
  const TrainReport b1 = RunTraining(c, part);
  EXPECT_FALSE(b1.finished);
  EXPECT_EQ(b1.iterations, 4);
  part.resume = true;
  part.max_iterations = 0;
  const TrainReport b2 = RunTraining(c, part);
  ASSERT_TRUE(b2.finished);
  ASSERT_EQ(b2.iteration_losses.size(), 2u);
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(b1.iteration_losses[i], a.iteration_losses[i]);
  EXPECT_NEAR(b2.iteration_losses[0], a.iteration_losses[4], 1e-5 * a.iteration_losses[4]);
  EXPECT_NEAR(b2.iteration_losses[1], a.iteration_losses[5], 1e-5 * a.iteration_losses[5]);
  ASSERT_EQ(b2.epochs.size(), 2u);
  EXPECT_NEAR(b2.epochs[1].train_loss, a.epochs[1].train_loss, 1e-5 * a.epochs[1].train_loss);
  ASSERT_TRUE(b2.epochs[1].validation);
  EXPECT_NEAR(b2.epochs[1].validation->rmse, a.epochs[1].validation->rmse, 1e-4);
  EXPECT_TRUE(FileExists(part.output_dir + "/metrics.csv"));
  EXPECT_TRUE(FileExists(part.output_dir + "/curves.png"));
  EXPECT_TRUE(FileExists(part.output_dir + "/model.s2dm"));

  // Resuming with another config is refused, naming the checkpoint.
  TrainConfig other = c;
  other.batch_size = 3;
  part.resume = true;
  try {
    RunTraining(other, part);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint.pt"), std::string::npos) << e.what();
  }
  // So is another architecture with the same parameter shapes up to the skips.
  TrainConfig with_skips = c;
  with_skips.model.decoder_skips = true;
  try {
    RunTraining(with_skips, part);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another training config"), std::string::npos)
        << e.what();
  }

  // The exported model evaluates like the network it came from.
  EvalOptions eo;
  eo.methods = {"model:" + part.output_dir + "/model.s2dm", "nearest"};
  eo.dataset = "synthetic:4242:2";
  eo.samples = {0, 30};
  eo.quiet = true;
  const EvalReport r = RunEvaluation(eo);
  ASSERT_EQ(r.rows.size(), 4u);
  EXPECT_EQ(r.rows[1].note, "needs samples");  // nearest at 0 samples
  EXPECT_GT(r.rows[2].metrics.rmse, 0);
}

TEST(Training, InitWeightsStartsFromAModelFileAndRefusesAnotherArchitecture) {
  TrainConfig c = TinyConfig();
  c.epochs = 1;
  c.val_data = "";
  TrainOptions first;
  first.output_dir = testing::MakeTempDir() + "/first";
  first.quiet = true;
  const std::string init = RunTraining(c, first).model_path;

  // A step of lr 1e-12 leaves the weights where they started: the exported
  // parameters are the initial file's (BN running statistics do move).
  TrainConfig tune = c;
  tune.init_weights = init;
  tune.seed = 99;  // a random init would differ completely
  tune.learning_rate = 1e-12;
  tune.momentum = 0;
  tune.weight_decay = 0;
  tune.iterations_per_epoch = 1;
  TrainOptions second;
  second.output_dir = testing::MakeTempDir() + "/second";
  second.quiet = true;
  const ModelFile before = ReadModelFile(init);
  const ModelFile after = ReadModelFile(RunTraining(tune, second).model_path);
  ASSERT_EQ(before.tensors.size(), after.tensors.size());
  int compared = 0;
  for (size_t i = 0; i < before.tensors.size(); ++i) {
    const ModelTensor& a = before.tensors[i];
    const ModelTensor& b = after.tensors[i];
    ASSERT_EQ(a.name, b.name);
    if (a.name.find("running_") != std::string::npos) continue;
    ++compared;
    for (size_t k = 0; k < a.values.size(); ++k)
      ASSERT_NEAR(a.values[k], b.values[k], 1e-3 * (1 + std::abs(a.values[k]))) << a.name;
  }
  EXPECT_GT(compared, 50);
  EXPECT_NE(after.notes.find("initial weights " + init), std::string::npos) << after.notes;

  // Another architecture, or a missing file, is refused naming the file.
  TrainConfig other = tune;
  other.model.decoder = "deconv2";
  try {
    RunTraining(other, second);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(init), std::string::npos) << what;
    EXPECT_NE(what.find("decoder=deconv2"), std::string::npos) << what;
  }
  other = tune;
  other.init_weights = second.output_dir + "/no_such.s2dm";
  try {
    RunTraining(other, second);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such.s2dm"), std::string::npos) << e.what();
  }
}

TEST(Evaluation, SparsificationRanksBySecondFillAgreementWhenAsked) {
  EvalOptions o;
  o.methods = {"nearest", "delaunay"};
  o.dataset = "synthetic:777:3";
  o.samples = {100};
  o.quiet = true;
  const EvalReport plain = RunEvaluation(o);
  o.confidence_disagreement = 0.05;
  const EvalReport agreement = RunEvaluation(o);
  ASSERT_EQ(plain.sparsification.size(), 2u);
  ASSERT_EQ(agreement.sparsification.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    const SparsificationCurve& a = plain.sparsification[k];
    const SparsificationCurve& b = agreement.sparsification[k];
    SCOPED_TRACE(a.method);
    std::printf("%s: AUSE %.4f -> %.4f, RMSE of the most confident half %.4f -> %.4f\n",
                a.method.c_str(), a.ause, b.ause, a.rmse[9], b.rmse[9]);
    // The same pixels and errors, ranked otherwise.
    EXPECT_NEAR(a.rmse.back(), b.rmse.back(), 1e-9);
    EXPECT_NEAR(a.oracle_rmse[9], b.oracle_rmse[9], 1e-9);
    EXPECT_GT(std::abs(a.rmse[9] - b.rmse[9]), 1e-4);
    // Where the two fills disagree, the errors are large: the ranking improves.
    EXPECT_LT(b.ause, 0.8 * a.ause);
  }
}

TEST(Evaluation, TableMatchesComputeDepthMetricsOnTheSamePredictions) {
  EvalOptions o;
  o.methods = {"nearest", "delaunay"};
  o.dataset = "synthetic:777:3";
  o.samples = {20, 100};
  o.quiet = true;
  o.output_dir = testing::MakeTempDir();
  o.num_panels = 1;
  o.panel_samples = 100;
  const EvalReport report = RunEvaluation(o);
  ASSERT_EQ(report.rows.size(), 4u);

  // Independently: the same crops and samples, predictions, metrics, averages.
  const std::vector<EvalFrame> frames = LoadEvalFrames(o.dataset, 0);
  ASSERT_EQ(frames.size(), 3u);
  ModelSpec geometry;  // eval's default crop geometry
  size_t row = 0;
  for (int m : o.samples) {
    for (const std::string& method : o.methods) {
      DepthPredictorOptions po;
      po.backend = method;
      auto predictor = DepthPredictor::Create(po);
      DepthMetricsAverage average;
      for (size_t i = 0; i < frames.size(); ++i) {
        SamplerOptions sampler;
        sampler.num_samples = m;
        const train::Sample s = train::MakeEvalSample(frames[i].rgb, frames[i].depth, geometry,
                                                      sampler, train::MixSeed(o.seed, i * 100003 + m));
        average.Add(ComputeDepthMetrics(predictor->PredictDepth(s.rgb, s.sparse), s.depth));
      }
      const EvalRow& r = report.rows[row++];
      EXPECT_EQ(r.method, method);
      EXPECT_EQ(r.samples, m);
      EXPECT_EQ(r.frames, 3u);
      EXPECT_NEAR(r.metrics.rmse, average.Mean().rmse, 1e-9);
      EXPECT_NEAR(r.metrics.rel, average.Mean().rel, 1e-9);
      EXPECT_NEAR(r.metrics.delta1, average.Mean().delta1, 1e-9);
      EXPECT_NEAR(r.metrics.irmse, average.Mean().irmse, 1e-9);
    }
  }
  // More samples help a nearest fill.
  EXPECT_LT(report.rows[2].metrics.rmse, report.rows[0].metrics.rmse);
  const std::string md = EvalTableMarkdown(report);
  EXPECT_NE(md.find("| nearest | 20 | 3 |"), std::string::npos) << md;
  const std::string csv = ReadTextFile(o.output_dir + "/eval.csv");
  EXPECT_NE(csv.find("synthetic:777:3,delaunay,100,3,"), std::string::npos) << csv;
  EXPECT_TRUE(FileExists(o.output_dir + "/accuracy_vs_samples.png"));
  EXPECT_TRUE(FileExists(o.output_dir + "/accuracy_vs_samples_delta1.png"));
  EXPECT_TRUE(FileExists(o.output_dir + "/panel_0_m100.png"));
  EXPECT_THROW(LoadEvalFrames("synthetic:oops", 0), Error);
  EXPECT_THROW(LoadEvalFrames("synthetic:777:3:1.5", 0), Error);
  // A third field paints the walls plain: the same views, the same depth, other colours.
  const auto plain = LoadEvalFrames("synthetic:777:3:1", 0);
  ASSERT_EQ(plain.size(), 3u);
  EXPECT_EQ(cv::norm(plain[0].depth, frames[0].depth, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(plain[0].rgb, frames[0].rgb, cv::NORM_L1), 0);

  // Per frame: one CSV line per frame and row; each row is compared with the
  // better fill of its count. The three frames are views of one room, which
  // the bootstrap resamples as one: no spread at all.
  const std::string per_frame = ReadTextFile(o.output_dir + "/per_frame.csv");
  EXPECT_EQ(std::count(per_frame.begin(), per_frame.end(), '\n'), 1 + 3 * 4) << per_frame;
  EXPECT_NE(per_frame.find("synthetic:777:3,nearest,20," + frames[0].name + ","),
            std::string::npos) << per_frame;
  for (size_t first = 0; first < report.rows.size(); first += 2) {
    const EvalRow& a = report.rows[first];
    const EvalRow& b = report.rows[first + 1];
    const EvalRow& best = a.metrics.rmse <= b.metrics.rmse ? a : b;
    for (const EvalRow* r : {&a, &b}) {
      ASSERT_EQ(r->per_frame.size(), 3u);
      EXPECT_NEAR(r->rmse_ci_low, r->metrics.rmse, 1e-12);
      EXPECT_NEAR(r->rmse_ci_high, r->metrics.rmse, 1e-12);
      EXPECT_EQ(r->baseline, best.method);
      EXPECT_NEAR(r->ratio_to_baseline, r->metrics.rmse / best.metrics.rmse, 1e-12);
      EXPECT_NEAR(r->ratio_ci_low, r->ratio_to_baseline, 1e-12);
      EXPECT_NEAR(r->ratio_ci_high, r->ratio_to_baseline, 1e-12);
    }
    EXPECT_EQ(best.ratio_ci_low, 1.0);
    EXPECT_EQ(best.ratio_ci_high, 1.0);
  }
  EXPECT_EQ(report.num_groups, 1);
  EXPECT_EQ(report.frame_groups, std::vector<int>(3, 0));
  EXPECT_NE(md.find("RMSE against the best classical fill"), std::string::npos) << md;
}

// The app's input: `s2d eval --sampler orb|vo` on real frames of a frame
// range. Every method sees the same corner samples (the same pixels, fewer
// than asked where corners run out), and the rows are those of a direct run.
TEST(Evaluation, CornerSamplersOnARealFrameRange) {
  for (const std::string sampler : {"orb", "vo"}) {
    EvalOptions o;
    o.methods = {"nearest", "delaunay"};
    o.dataset = testing::SharedData("kitchen_sequence") + "[400:500:50]";
    o.samples = {200};
    o.sampler.method = sampler;
    o.quiet = true;
    const EvalReport report = RunEvaluation(o);
    ASSERT_EQ(report.rows.size(), 2u);
    ASSERT_EQ(report.frame_names.size(), 2u);  // frames 400 and 450
    const std::vector<EvalFrame> frames = LoadEvalFrames(o.dataset, 0);
    DepthPredictorOptions po;
    po.backend = "delaunay";
    auto predictor = DepthPredictor::Create(po);
    DepthMetricsAverage average;
    for (size_t i = 0; i < frames.size(); ++i) {
      SamplerOptions so = o.sampler;
      so.num_samples = 200;
      const train::Sample s = train::MakeEvalSample(frames[i].rgb, frames[i].depth, ModelSpec(),
                                                    so, train::MixSeed(o.seed, i * 100003 + 200));
      const int n = CountSamples(s.sparse);
      EXPECT_GT(n, 50) << sampler;
      EXPECT_LE(n, 200) << sampler;
      average.Add(ComputeDepthMetrics(predictor->PredictDepth(s.rgb, s.sparse), s.depth));
    }
    EXPECT_NEAR(report.rows[1].metrics.rmse, average.Mean().rmse, 1e-9) << sampler;
    EXPECT_GT(report.rows[1].metrics.rmse, 0.05) << sampler;  // real frames, corner samples
  }
}

TEST(Evaluation, BootstrapIntervalsResamplePairedGroupsOfFrames) {
  const std::vector<double> b = {0.1, 0.4, 0.2, 0.9, 0.3};
  std::vector<double> a;
  for (double v : b) a.push_back(2 * v);
  // Paired: every resample has exactly the ratio 2, however spread the frames.
  const Interval ratio = BootstrapMeanRatio(a, b);
  EXPECT_NEAR(ratio.low, 2.0, 1e-12);
  EXPECT_NEAR(ratio.high, 2.0, 1e-12);
  // The mean of b: inside its interval, the interval inside [min, max].
  const Interval mean = BootstrapMeanRatio(b);
  EXPECT_LT(mean.low, 0.38);
  EXPECT_GT(mean.high, 0.38);
  EXPECT_GE(mean.low, 0.1);
  EXPECT_LE(mean.high, 0.9);
  // Reproducible, and one value has no spread.
  EXPECT_EQ(BootstrapMeanRatio(b).low, mean.low);
  EXPECT_EQ(BootstrapMeanRatio({0.5}).low, 0.5);
  EXPECT_EQ(BootstrapMeanRatio({0.5}).high, 0.5);
  EXPECT_THROW(BootstrapMeanRatio(a, {1.0}), Error);
  EXPECT_THROW(BootstrapMeanRatio(a, b, {0, 1}), Error);

  // Groups are resampled whole: alike frames in a group widen the interval,
  // and a single group has no spread.
  const std::vector<double> v = {0.1, 0.12, 0.9, 0.88, 0.5, 0.52};
  const Interval frames = BootstrapMeanRatio(v);
  const Interval rooms = BootstrapMeanRatio(v, {}, {0, 0, 1, 1, 2, 2});
  EXPECT_LT(rooms.low, frames.low);
  EXPECT_GT(rooms.high, frames.high);
  const Interval one = BootstrapMeanRatio(v, {}, std::vector<int>(6, 7));
  EXPECT_NEAR(one.low, 3.02 / 6, 1e-12);
  EXPECT_NEAR(one.high, 3.02 / 6, 1e-12);
}

TEST(Plot, DrawsSeriesInsideTheImage) {
  PlotSeries s{"a", {1, 2, 3}, {0.5, 0.2, 0.1}};
  PlotOptions o;
  const cv::Mat img = DrawPlot({s}, o);
  ASSERT_EQ(img.size(), cv::Size(o.width, o.height));
  // The series colour appears (blue-ish line), the plot is not blank.
  cv::Mat blue;
  cv::inRange(img, cv::Scalar(170, 110, 20), cv::Scalar(190, 130, 45), blue);
  EXPECT_GT(cv::countNonZero(blue), 100);
  const cv::Mat empty = DrawPlot({}, o);
  EXPECT_EQ(empty.size(), img.size());
}

}  // namespace
}  // namespace s2d

namespace s2d {
namespace {

// A made-up frame: textured colour with a black square, depth 2 m on the left
// half and 3 m on the right (a step at x = 80).
void KinectTestFrame(cv::Mat* rgb, cv::Mat* depth) {
  *rgb = cv::Mat(120, 160, CV_8UC3);
  cv::randu(*rgb, cv::Scalar::all(60), cv::Scalar::all(220));
  (*rgb)(cv::Rect(10, 10, 20, 20)).setTo(cv::Scalar::all(5));
  *depth = cv::Mat(120, 160, CV_32F, cv::Scalar(2.0f));
  (*depth)(cv::Rect(80, 0, 80, 120)).setTo(cv::Scalar(3.0f));
}

SensorEffectsConfig OnlyEffect(const std::string& name) {
  SensorEffectsConfig c;
  c.probability = 1;
  c.motion_blur_max_px = name == "blur" ? 8 : 0;
  c.jpeg_quality_min = name == "jpeg" ? 40 : 0;
  c.vignetting_max = name == "vignetting" ? 0.4 : 0;
  c.misregistration_max_px = name == "shift" ? 3 : 0;
  c.depth_quantisation = name == "quantisation";
  c.dark_hole_intensity = name == "holes" ? 20 : 0;
  return c;
}

TEST(Training, SensorEffectsAreKinectLike) {
  cv::Mat rgb0, depth0;
  KinectTestFrame(&rgb0, &depth0);
  auto apply = [&](const SensorEffectsConfig& c, uint64_t seed, cv::Mat* rgb, cv::Mat* depth) {
    *rgb = rgb0.clone();
    *depth = depth0.clone();
    std::mt19937_64 rng(seed);
    train::ApplySensorEffects(c, rng, rgb, depth);
  };
  cv::Mat rgb, depth;
  // Off: nothing changes.
  SensorEffectsConfig off;
  apply(off, 1, &rgb, &depth);
  EXPECT_EQ(cv::norm(rgb, rgb0, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(depth, depth0, cv::NORM_INF), 0);
  // Dark surfaces lose their depth, the rest keeps it.
  apply(OnlyEffect("holes"), 1, &rgb, &depth);
  EXPECT_EQ(cv::countNonZero(depth(cv::Rect(10, 10, 20, 20))), 0);
  EXPECT_EQ(cv::countNonZero(depth), 160 * 120 - 400);
  // Disparity in 1/8 px: depth = fb / (n / 8), within half a step of the truth.
  apply(OnlyEffect("quantisation"), 1, &rgb, &depth);
  const double fb = 585.0 * 0.075 * 160 / 640;
  for (const auto& [x, z] : {std::pair<int, double>{10, 2.0}, {120, 3.0}}) {
    const double q = depth.at<float>(50, x);
    const double eighths = 8 * fb / q;
    EXPECT_NEAR(eighths, std::round(eighths), 1e-3) << z;
    EXPECT_LE(std::abs(q - z), 0.5 * z * z / (8 * fb) + 1e-6) << z;
    EXPECT_GT(std::abs(q - z), 1e-4) << z;  // at 160 px the steps are centimetres
  }
  // Misregistration moves the depth step by the same few pixels everywhere.
  int shifted = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    apply(OnlyEffect("shift"), seed, &rgb, &depth);
    int step_x = -1;
    for (int x = 1; x < 160; ++x)
      if (depth.at<float>(60, x) > 2.5f && depth.at<float>(60, x - 1) < 2.5f) step_x = x;
    ASSERT_GE(step_x, 77);
    ASSERT_LE(step_x, 83);
    shifted += step_x != 80;
    EXPECT_EQ(cv::norm(rgb, rgb0, cv::NORM_INF), 0);  // colour stays
  }
  EXPECT_GE(shifted, 4);
  // Vignetting darkens the corners, not the centre.
  SensorEffectsConfig vignetting = OnlyEffect("vignetting");
  double corner = 0, centre = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    apply(vignetting, seed, &rgb, &depth);
    corner += cv::mean(rgb(cv::Rect(140, 100, 20, 20)))[0] /
              cv::mean(rgb0(cv::Rect(140, 100, 20, 20)))[0];
    centre +=
        cv::mean(rgb(cv::Rect(70, 50, 20, 20)))[0] / cv::mean(rgb0(cv::Rect(70, 50, 20, 20)))[0];
  }
  EXPECT_LT(corner / 8, 0.93);
  EXPECT_GT(centre / 8, 0.98);
  // Motion blur smooths the texture; JPEG changes it a little; depth stays.
  auto texture = [](const cv::Mat& m) {
    cv::Mat grey, lap;
    cv::cvtColor(m, grey, cv::COLOR_RGB2GRAY);
    cv::Laplacian(grey, lap, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(lap, mean, sd);
    return sd[0];
  };
  double blurred = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    apply(OnlyEffect("blur"), seed, &rgb, &depth);
    blurred += texture(rgb) / texture(rgb0);
    EXPECT_EQ(cv::norm(depth, depth0, cv::NORM_INF), 0);
  }
  EXPECT_LT(blurred / 8, 0.7);
  apply(OnlyEffect("jpeg"), 1, &rgb, &depth);
  EXPECT_GT(cv::norm(rgb, rgb0, cv::NORM_L1), 0);
  EXPECT_LT(cv::norm(rgb, rgb0, cv::NORM_L1) / rgb.total() / 3, 40);
  // Bad settings name the field.
  SensorEffectsConfig bad;
  bad.probability = 1.5;
  EXPECT_THROW(bad.Check(), Error);
  bad = SensorEffectsConfig();
  bad.jpeg_quality_min = 99;
  EXPECT_THROW(bad.Check(), Error);
}

}  // namespace
}  // namespace s2d
