// Sparse-to-Dense network, model file and the cnn / torchscript backends.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "fills/fills.h"
#include "network.h"
#include "onednn_encoder.h"
#include "s2d/core/error.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/model_file.h"
#include "testing/testing.h"

namespace s2d::net {
namespace {

constexpr char kPython[] = "/usr/bin/python3";

ModelSpec SmallSpec(int layers, const std::string& decoder, const std::string& modality,
                    const std::string& first_layer, int h = 40, int w = 52) {
  ModelSpec spec;
  spec.encoder_layers = layers;
  spec.decoder = decoder;
  spec.modality = modality;
  spec.first_layer = first_layer;
  spec.input_height = spec.output_height = h;
  spec.input_width = spec.output_width = w;
  spec.resize_height = h;
  return spec;
}

// Random BN affine parameters and running statistics, so that folding and
// file round trips are tested on non-trivial values.
void RandomiseBatchNorm(torch::nn::Module& net, uint64_t seed) {
  torch::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& m : net.modules(false)) {
    if (auto* bn = m->as<torch::nn::BatchNorm2d>()) {
      const int64_t c = bn->options.num_features();
      bn->weight.copy_(0.5 + torch::rand({c}));
      bn->bias.copy_(0.1 * torch::randn({c}));
      bn->running_mean.copy_(0.1 * torch::randn({c}));
      bn->running_var.copy_(0.5 + torch::rand({c}));
    }
  }
}

torch::Tensor RandomInput(const ModelSpec& spec, int64_t n, int64_t h, int64_t w) {
  torch::Tensor x = torch::randn({n, spec.InputChannels(), h, w});
  if (spec.UsesDepth()) {
    torch::Tensor d = 0.5 + 4 * torch::rand({n, 1, h, w});
    x.narrow(1, spec.RgbChannels(), 1).copy_(d * (torch::rand({n, 1, h, w}) < 0.05));
  }
  return x;
}

// Scales the head so that max |output| = 3 (metres, like a trained model):
// random BN statistics otherwise blow ResNet outputs up to 1e4, where an
// absolute 1e-4 tolerance would test float rounding, not equivalence.
void ScaleOutput(SparseToDenseNet& net, const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  const bool training = net->is_training();
  net->eval();
  const double peak = net->forward(x).abs().max().item<double>();
  net->named_parameters()["conv3.weight"].mul_(3.0 / peak);
  net->train(training);
}

// A second network with the same spec and weights.
SparseToDenseNet CloneNet(SparseToDenseNet& net) {
  SparseToDenseNet copy(net->spec());
  torch::NoGradGuard no_grad;
  auto params = net->named_parameters();
  for (auto& p : copy->named_parameters()) p.value().copy_(params[p.key()]);
  auto buffers = net->named_buffers();
  for (auto& b : copy->named_buffers()) b.value().copy_(buffers[b.key()]);
  copy->eval();
  return copy;
}

double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no s2d::Error thrown)";
}

bool PythonTorchAvailable() {
  static const bool ok =
      std::system((std::string(kPython) + " -c 'import torch' >/dev/null 2>&1").c_str()) == 0;
  return ok;
}

// ---------------------------------------------------------------- shapes

struct Combination {
  int layers;
  std::string decoder, modality, first_layer;
};

// What ctest's log shows for GetParam() (gtest's default is the raw bytes).
void PrintTo(const Combination& c, std::ostream* os) {
  *os << "resnet" << c.layers << " " << c.decoder << " " << c.modality << " " << c.first_layer;
}

class NetworkShapeTest : public ::testing::TestWithParam<Combination> {};

TEST_P(NetworkShapeTest, OutputShapeAndTrainingStep) {
  const Combination& c = GetParam();
  // Odd sizes on purpose: the encoder rounds up, the head upsamples to the output size.
  ModelSpec spec = SmallSpec(c.layers, c.decoder, c.modality, c.first_layer, 37, 45);
  spec.output_height = 50;
  spec.output_width = 61;
  torch::manual_seed(1);
  SparseToDenseNet net(spec);
  net->train();
  // chandrop drops a sample's whole 1-channel "d" input 20 % of the time: a
  // larger batch keeps some input alive for the gradient check.
  const int64_t n = c.first_layer == "chandrop" ? 8 : 2;
  torch::Tensor x = RandomInput(spec, n, 37, 45);
  torch::Tensor y = net->forward(x);
  EXPECT_EQ(y.sizes(), torch::IntArrayRef({n, 1, 50, 61}));
  EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
  // Gradients reach the first layer (the graph is connected end to end).
  y.mean().backward();
  const std::string probe = "conv1.";
  torch::Tensor first_grad;
  for (const auto& p : net->named_parameters()) {
    if (p.key().rfind(probe, 0) == 0) first_grad = p.value().grad();
  }
  ASSERT_TRUE(first_grad.defined());
  EXPECT_GT(first_grad.abs().sum().item<double>(), 0);
  // Eval-mode forward with another target size.
  net->eval();
  torch::NoGradGuard no_grad;
  EXPECT_EQ(net->Forward(x.narrow(0, 0, 1), 20, 30).sizes(), torch::IntArrayRef({1, 1, 20, 30}));
}

// Every decoder x modality x first layer on ResNet-18; ResNet-34 and -50
// (which only change the encoder's blocks and channel counts) with every
// decoder, the modalities and first layers rotating. The full 108-way product
// takes 2 minutes on 2 cores, mostly building ResNet-50 UpProj 36 times.
std::vector<Combination> AllCombinations() {
  const std::vector<std::string> decoders = {"deconv2", "deconv3", "upconv", "upproj"};
  const std::vector<std::string> modalities = {"rgb", "rgbd", "d"};
  const std::vector<std::string> firsts = {"conv", "depthwise", "chandrop"};
  std::vector<Combination> out;
  for (const auto& decoder : decoders) {
    for (const auto& modality : modalities) {
      for (const auto& first : firsts) out.push_back({18, decoder, modality, first});
    }
  }
  for (int layers : {34, 50}) {
    for (size_t i = 0; i < decoders.size(); ++i) {
      out.push_back({layers, decoders[i], modalities[(i + layers) % 3], firsts[(i + layers / 2) % 3]});
    }
  }
  return out;
}

INSTANTIATE_TEST_SUITE_P(AllVariants, NetworkShapeTest, ::testing::ValuesIn(AllCombinations()),
                         [](const ::testing::TestParamInfo<Combination>& info) {
                           const Combination& c = info.param;
                           return "resnet" + std::to_string(c.layers) + "_" + c.decoder + "_" +
                                  c.modality + "_" + c.first_layer;
                         });

TEST(Network, ParameterNamesFollowTheAuthors) {
  SparseToDenseNet net(SmallSpec(18, "upproj", "rgbd", "conv"));
  std::set<std::string> names;
  for (const auto& p : net->named_parameters()) names.insert(p.key());
  for (const auto& b : net->named_buffers()) names.insert(b.key());
  for (const char* name :
       {"conv1.weight", "bn1.running_mean", "layer1.0.conv1.weight", "layer2.0.downsample.0.weight",
        "layer2.0.downsample.1.running_var", "layer4.1.bn2.bias", "conv2.weight", "bn2.weight",
        "decoder.layer1.upper_branch.conv1.weight", "decoder.layer1.upper_branch.batchnorm2.weight",
        "decoder.layer4.bottom_branch.batchnorm.running_var", "conv3.weight"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
  EXPECT_FALSE(names.count("conv3.bias"));
  EXPECT_FALSE(names.count("layer1.0.downsample.0.weight"));  // 64 -> 64, stride 1
  // ResNet-18 UpProj: 512 -> 256 bottleneck, decoder 256 -> 16, head 16 -> 1.
  auto params = net->named_parameters();
  EXPECT_EQ(params["conv2.weight"].sizes(), torch::IntArrayRef({256, 512, 1, 1}));
  EXPECT_EQ(params["decoder.layer4.bottom_branch.conv.weight"].sizes(),
            torch::IntArrayRef({16, 32, 5, 5}));
  EXPECT_EQ(params["conv3.weight"].sizes(), torch::IntArrayRef({1, 16, 3, 3}));
  SparseToDenseNet r50(SmallSpec(50, "deconv3", "d", "conv"));
  auto p50 = r50->named_parameters();
  EXPECT_EQ(p50["conv1.weight"].sizes(), torch::IntArrayRef({64, 1, 7, 7}));
  EXPECT_EQ(p50["layer1.0.conv3.weight"].sizes(), torch::IntArrayRef({256, 64, 1, 1}));
  EXPECT_EQ(p50["decoder.layer1.deconv3.weight"].sizes(), torch::IntArrayRef({1024, 512, 3, 3}));
  EXPECT_EQ(p50["conv3.weight"].sizes(), torch::IntArrayRef({1, 64, 3, 3}));
}

TEST(Network, AuthorsInitialisation) {
  torch::manual_seed(3);
  SparseToDenseNet net(SmallSpec(18, "upproj", "rgbd", "conv"));
  auto params = net->named_parameters();
  // N(0, sqrt(2 / (k*k*out))): conv2 of layer4 blocks: 3*3*512.
  const double expected_std = std::sqrt(2.0 / (9 * 512));
  const double std = params["layer4.0.conv2.weight"].std().item<double>();
  EXPECT_NEAR(std, expected_std, 0.02 * expected_std);
  EXPECT_NEAR(params["layer4.0.conv2.weight"].mean().item<double>(), 0, 0.02 * expected_std);
  EXPECT_EQ(params["bn1.weight"].min().item<double>(), 1.0);
  EXPECT_EQ(params["bn1.bias"].abs().max().item<double>(), 0.0);
}

// The authors' 228x304 sizes: 114x152 after conv1, 8x10 after layer4, 128x160 after the decoder.
TEST(Network, AuthorsSizesAt228x304) {
  ModelSpec spec;  // defaults: ResNet-18 UpProj RGBd 228x304
  SparseToDenseNet net(spec);
  net->eval();
  torch::NoGradGuard no_grad;
  torch::Tensor x = RandomInput(spec, 1, 228, 304);
  EXPECT_EQ(net->forward(x).sizes(), torch::IntArrayRef({1, 1, 228, 304}));
}

// ---------------------------------------------------------------- inference speed-ups

class InferenceEquivalenceTest : public ::testing::TestWithParam<std::tuple<int, std::string>> {};

TEST_P(InferenceEquivalenceTest, FastUpProjectionAndFoldedBatchNormMatch) {
  const auto& [layers, decoder] = GetParam();
  const ModelSpec spec = SmallSpec(layers, decoder, "rgbd", layers == 18 ? "depthwise" : "conv");
  torch::manual_seed(5);
  SparseToDenseNet reference(spec);
  RandomiseBatchNorm(*reference, 6);
  torch::Tensor x = RandomInput(spec, 1, 41, 55);  // odd: borders of the fast form
  ScaleOutput(reference, x);
  reference->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor y = reference->forward(x);
  for (auto [fold, fast] : {std::pair{false, true}, {true, false}, {true, true}}) {
    SparseToDenseNet net = CloneNet(reference);
    net->PrepareForInference(fold, fast);
    torch::InferenceMode inference;
    EXPECT_LE(MaxAbsDiff(net->forward(x), y), 1e-4)
        << "fold_batchnorm=" << fold << " fast_upproj=" << fast;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Decoders, InferenceEquivalenceTest,
    ::testing::Values(std::tuple{18, "deconv2"}, std::tuple{18, "deconv3"}, std::tuple{18, "upconv"},
                      std::tuple{18, "upproj"}, std::tuple{34, "upproj"},
                      std::tuple{50, "deconv3"}));

// At the authors' 228x304 with the default model, fast up-projection alone.
TEST(Network, FastUpProjectionEqualsUnpoolAtDefaultSize) {
  ModelSpec spec;
  torch::manual_seed(8);
  SparseToDenseNet slow(spec);
  RandomiseBatchNorm(*slow, 9);
  torch::Tensor x = RandomInput(spec, 1, 228, 304);
  ScaleOutput(slow, x);
  slow->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor y = slow->forward(x);
  SparseToDenseNet fast = CloneNet(slow);
  fast->PrepareForInference(false, true);
  EXPECT_LE(MaxAbsDiff(fast->forward(x), y), 1e-4);
  // Sanity of the comparison itself: a perturbed weight is detected.
  SparseToDenseNet wrong = CloneNet(slow);
  wrong->named_parameters()["decoder.layer2.bottom_branch.conv.weight"].mul_(1.01);
  wrong->PrepareForInference(false, true);
  EXPECT_GT(MaxAbsDiff(wrong->forward(x), y), 1e-3);
}

// Every encoder form of the fully prepared network (fold + fast) at the
// authors' size, then at another size and back (the oneDNN primitives are
// rebuilt for each new shape).
TEST(Network, InferenceEncodersMatchThePlainNetworkAcrossSizes) {
  using Encoder = SparseToDenseNetImpl::InferenceEncoder;
  ModelSpec spec;
  torch::manual_seed(31);
  SparseToDenseNet plain(spec);
  RandomiseBatchNorm(*plain, 32);
  const torch::Tensor x = RandomInput(spec, 1, 228, 304);
  const torch::Tensor x2 = RandomInput(spec, 1, 240, 320);
  ScaleOutput(plain, x);
  plain->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor y = plain->forward(x);
  const torch::Tensor y2 = plain->Forward(x2, 240, 320);
  for (Encoder encoder : {Encoder::kAten, Encoder::kAtenOneDnn, Encoder::kOneDnn}) {
    SparseToDenseNet net = CloneNet(plain);
    net->PrepareForInference(true, true, encoder);
    torch::InferenceMode inference;
    EXPECT_LE(MaxAbsDiff(net->forward(x), y), 1e-4) << int(encoder);
    EXPECT_LE(MaxAbsDiff(net->Forward(x2, 240, 320), y2), 1e-4) << int(encoder);
    EXPECT_LE(MaxAbsDiff(net->forward(x), y), 1e-4) << int(encoder) << " (back to 228x304)";
  }
}

// The shipped inference path for every modality and first layer (the stem
// conv sees 1, 3 or 4 channels, or the depthwise layer's output).
// decoder_skips: every decoder layer gets its encoder level's projection;
// odd sizes (the decoder maps are cropped to the encoder's); learning reaches
// the projections; the inference forms give the same output; and the skips
// really take part (zeroing them changes the output).
TEST(Network, DecoderSkipsReachEveryScaleAndSurviveInferencePreparation) {
  using Encoder = SparseToDenseNetImpl::InferenceEncoder;
  for (const auto& [layers, decoder] :
       std::vector<std::pair<int, std::string>>{{18, "upproj"}, {50, "deconv3"}}) {
    ModelSpec spec = SmallSpec(layers, decoder, "rgbd", "conv", 37, 45);
    spec.decoder_skips = true;
    torch::manual_seed(41);
    SparseToDenseNet net(spec);
    std::set<std::string> names;
    for (const auto& p : net->named_parameters()) names.insert(p.key());
    for (int i = 1; i <= 4; ++i) {
      EXPECT_TRUE(names.count("decoder.skip" + std::to_string(i) + ".weight")) << i;
    }
    net->train();
    for (const auto& p : net->named_parameters()) {
      if (p.key().rfind("decoder.skip", 0) == 0) {
        EXPECT_EQ(p.value().abs().max().item<double>(), 0) << p.key() << " starts closed";
      }
    }
    const torch::Tensor x = RandomInput(spec, 2, 37, 45);
    net->forward(x).mean().backward();
    for (const auto& p : net->named_parameters()) {
      if (p.key().rfind("decoder.skip", 0) == 0 && p.key().find("weight") != std::string::npos) {
        EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0) << p.key();
      }
    }
    RandomiseBatchNorm(*net, 42);
    {  // They start at zero; give them weights, as training would.
      torch::NoGradGuard no_grad;
      for (auto& p : net->named_parameters()) {
        if (p.key().rfind("decoder.skip", 0) == 0) p.value().normal_(0, 0.3);
      }
    }
    const torch::Tensor x1 = x.narrow(0, 0, 1);
    ScaleOutput(net, x1);
    net->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor y = net->forward(x1);
    EXPECT_EQ(y.sizes(), torch::IntArrayRef({1, 1, spec.output_height, spec.output_width}));
    for (Encoder encoder : {Encoder::kAten, Encoder::kAtenOneDnn, Encoder::kOneDnn}) {
      SparseToDenseNet prepared = CloneNet(net);
      prepared->PrepareForInference(true, true, encoder);
      torch::InferenceMode inference;
      EXPECT_LE(MaxAbsDiff(prepared->forward(x1), y), 1e-4) << layers << " " << int(encoder);
    }
    SparseToDenseNet no_skips = CloneNet(net);
    for (auto& p : no_skips->named_parameters()) {
      if (p.key().rfind("decoder.skip", 0) == 0) p.value().zero_();
    }
    EXPECT_GT(MaxAbsDiff(no_skips->forward(x1), y), 1e-3) << layers;
  }
}

TEST(Network, PreparedNetworkMatchesForEveryModalityAndFirstLayer) {
  // Each modality once and each first layer once (all nine take long).
  for (const auto& [modality, first] : std::vector<std::pair<std::string, std::string>>{
         {"rgb", "depthwise"}, {"rgbd", "chandrop"}, {"d", "conv"}}) {
    const ModelSpec spec = SmallSpec(18, "upproj", modality, first);
    torch::manual_seed(35);
    SparseToDenseNet plain(spec);
    RandomiseBatchNorm(*plain, 36);
    const torch::Tensor x = RandomInput(spec, 1, 40, 52);
    ScaleOutput(plain, x);
    plain->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor y = plain->forward(x);
    SparseToDenseNet net = CloneNet(plain);
    net->PrepareForInference(true, true);
    torch::InferenceMode inference;
    EXPECT_LE(MaxAbsDiff(net->forward(x), y), 1e-4) << modality << " " << first;
  }
}

// The oneDNN encoder on its own against LibTorch ops: stem + ReLU + max pool,
// a block with a strided downsample, an identity block (its residual is added
// in place), a bottleneck; odd sizes; Winograd really used where offered.
TEST(OneDnnEncoder, MatchesLibTorchOpsAndUsesWinograd) {
  if (!OneDnnEncoderAvailable()) GTEST_SKIP() << "built without oneDNN";
  torch::manual_seed(33);
  auto conv = [](int64_t out, int64_t in, int64_t k, int64_t stride) {
    return EncoderConv{torch::randn({out, in, k, k}) * std::sqrt(2.0 / (k * k * in)),
                       0.1 * torch::randn({out}), stride, k / 2};
  };
  EncoderLayers layers;
  layers.stem = conv(16, 4, 7, 2);
  EncoderBlock down{{conv(32, 16, 3, 2), conv(32, 32, 3, 1)}, true, conv(32, 16, 1, 2)};
  EncoderBlock same{{conv(32, 32, 3, 1), conv(32, 32, 3, 1)}, false, {}};
  layers.blocks = {down, same};
  layers.bottleneck = conv(16, 32, 1, 1);
  auto apply = [](const torch::Tensor& x, const EncoderConv& c) {
    return at::conv2d(x, c.weight, c.bias, c.stride, c.padding);
  };
  auto reference = [&](const torch::Tensor& x) {
    torch::Tensor r = torch::max_pool2d(torch::relu(apply(x, layers.stem)), {3, 3}, {2, 2}, {1, 1});
    for (const EncoderBlock& b : layers.blocks) {
      torch::Tensor t = torch::relu(apply(r, b.convs[0]));
      r = torch::relu(apply(t, b.convs[1]) + (b.has_downsample ? apply(r, b.downsample) : r));
    }
    return apply(r, layers.bottleneck);
  };
  const torch::Tensor x = torch::randn({2, 4, 45, 61});
  const torch::Tensor expected = reference(x);

  OneDnnEncoder encoder(layers);
  const torch::Tensor got = encoder.Forward(x);
  ASSERT_EQ(got.sizes(), expected.sizes());
  EXPECT_LE(MaxAbsDiff(got, expected), 1e-4 * expected.abs().max().item<double>());
  // oneDNN offers f32 Winograd on AVX-512 CPUs (the three stride-1 3x3 convs).
  if (__builtin_cpu_supports("avx512f")) EXPECT_EQ(encoder.WinogradConvs(), 3);
  // Another shape and back: plans are kept per shape and give the same numbers.
  const torch::Tensor x2 = torch::randn({1, 4, 32, 40});
  const torch::Tensor expected2 = reference(x2);
  EXPECT_LE(MaxAbsDiff(encoder.Forward(x2), expected2),
            1e-4 * expected2.abs().max().item<double>());
  EXPECT_EQ(MaxAbsDiff(encoder.Forward(x), got), 0.0);
}

// Training with the fast up-projection: the same forward output and the same
// gradients on the registered 5x5 weights as unpool + 5x5, BN in train mode.
TEST(Network, FastUpProjectionTrainsLikeUnpool) {
  for (const std::string decoder : {"upproj", "upconv"}) {
    const ModelSpec spec = SmallSpec(18, decoder, "rgbd", "conv");
    torch::manual_seed(11);
    SparseToDenseNet slow(spec);
    RandomiseBatchNorm(*slow, 12);
    SparseToDenseNet fast = CloneNet(slow);
    fast->UseFastUpprojForTraining();
    slow->train();
    fast->train();
    const torch::Tensor x = RandomInput(spec, 2, 40, 52);
    const torch::Tensor y_slow = slow->forward(x), y_fast = fast->forward(x);
    EXPECT_LE(MaxAbsDiff(y_fast, y_slow), 1e-4) << decoder;
    y_slow.square().mean().backward();
    y_fast.square().mean().backward();
    const auto slow_params = slow->named_parameters(), fast_params = fast->named_parameters();
    const std::string probe = decoder == "upproj" ? "decoder.layer2.upper_branch.conv1.weight"
                                                  : "decoder.layer2.conv.weight";
    const torch::Tensor g_slow = slow_params[probe].grad(), g_fast = fast_params[probe].grad();
    ASSERT_TRUE(g_slow.defined() && g_fast.defined()) << probe;
    EXPECT_GT(g_slow.abs().max().item<double>(), 0) << probe;
    double worst = 0;
    for (const auto& p : slow_params) {
      const torch::Tensor gs = p.value().grad(), gf = fast_params[p.key()].grad();
      ASSERT_EQ(gs.defined(), gf.defined()) << p.key();
      if (gs.defined()) {
        worst = std::max(worst, MaxAbsDiff(gs, gf) / (1e-6 + gs.abs().max().item<double>()));
      }
    }
    EXPECT_LE(worst, 1e-3) << decoder << ": largest relative gradient difference";
  }
}

// ---------------------------------------------------------------- pre-filled / residual depth

TEST(Network, ResidualNetStartsAsItsPrefilledInputAndLearnsAwayFromIt) {
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv");
  spec.depth_prefill = "delaunay";
  spec.predict_residual = true;
  torch::manual_seed(13);
  SparseToDenseNet net(spec);
  cv::Mat rgb(40, 52, CV_8UC3, cv::Scalar(90, 120, 30));
  cv::Mat sparse(40, 52, CV_32F, cv::Scalar(0));
  sparse.at<float>(3, 4) = 2.f;
  sparse.at<float>(35, 6) = 3.f;
  sparse.at<float>(20, 48) = 4.f;
  sparse.at<float>(5, 40) = 2.5f;
  const torch::Tensor x = MakeInputTensor(spec, rgb, sparse);
  net->eval();
  const torch::Tensor y = net->forward(x);
  EXPECT_LE(MaxAbsDiff(y, x.narrow(1, 3, 1)), 1e-6);  // untrained = the fill
  // One SGD step on a target away from the fill moves the output.
  net->train();
  torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(0.1));
  const torch::Tensor loss = (net->forward(x) - (x.narrow(1, 3, 1) + 1)).abs().mean();
  loss.backward();
  opt.step();
  net->eval();
  EXPECT_GT(MaxAbsDiff(net->forward(x), y), 1e-3);
}

// The gated-net tests' input, 52x40: an image of two colours (left and right
// half) and 12 samples on a diagonal at 1.5 to 3 m.
cv::Mat TwoColourRgb() {
  cv::Mat rgb(40, 52, CV_8UC3, cv::Scalar(90, 120, 30));
  rgb(cv::Rect(26, 0, 26, 40)).setTo(cv::Scalar(200, 40, 160));
  return rgb;
}
cv::Mat DiagonalSamples() {
  cv::Mat sparse(40, 52, CV_32F, cv::Scalar(0));
  for (int k = 0; k < 12; ++k) sparse.at<float>(3 + 3 * k, 2 + 4 * k) = 1.5f + (k % 4) * 0.5f;
  return sparse;
}

// Trains only the head (conv3) of net towards target, L1 with Adam, and
// returns the mean L1 before and after. Only the head: one image is no batch
// for BN statistics; Adam: L1 with plain SGD oscillates on a single image.
std::pair<double, double> FitHeadTo(SparseToDenseNet& net, const torch::Tensor& x,
                                    const torch::Tensor& target, double lr, int iterations) {
  torch::AutoGradMode grad(true);
  const auto l1 = [&] { return (net->forward(x) - target).abs().mean(); };
  const double before = l1().item<double>();
  std::vector<torch::Tensor> head;
  for (const auto& p : net->named_parameters())
    if (p.key().rfind("conv3", 0) == 0) head.push_back(p.value());
  torch::optim::Adam opt(head, torch::optim::AdamOptions(lr));
  for (int it = 0; it < iterations; ++it) {
    opt.zero_grad();
    l1().backward();
    opt.step();
  }
  return {before, l1().item<double>()};
}

TEST(Network, GatedFillPairStartsAtTheirMeanAndLearnsWhichFillToTrust) {
  using Encoder = SparseToDenseNetImpl::InferenceEncoder;
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv", 40, 52);
  spec.depth_prefill = "bilateral+delaunay";
  spec.predict_residual = true;
  EXPECT_EQ(spec.InputChannels(), 5);
  const cv::Mat rgb = TwoColourRgb(), sparse = DiagonalSamples();
  // Channels 3 and 4 are exactly the two fills.
  const torch::Tensor x = MakeInputTensor(spec, rgb, sparse);
  const cv::Mat bilateral = internal::FillBilateral(rgb, sparse);
  const cv::Mat delaunay = internal::FillDelaunay(sparse);
  auto a = x.accessor<float, 4>();
  for (int y = 0; y < 40; y += 3) {
    for (int c = 0; c < 52; c += 5) {
      EXPECT_FLOAT_EQ(a[0][3][y][c], bilateral.at<float>(y, c));
      EXPECT_FLOAT_EQ(a[0][4][y][c], delaunay.at<float>(y, c));
    }
  }
  ASSERT_GT(cv::norm(bilateral, delaunay, cv::NORM_INF), 0.1);  // the test needs them to differ
  torch::manual_seed(17);
  SparseToDenseNet net(spec);
  net->eval();
  const torch::Tensor mean = 0.5 * (x.narrow(1, 3, 1) + x.narrow(1, 4, 1));
  EXPECT_LE(MaxAbsDiff(net->forward(x), mean), 1e-6);  // untrained = the mean of the fills
  // Trained towards the Delaunay fill, the gate closes: the output moves to it.
  const auto [before, after] = FitHeadTo(net, x, x.narrow(1, 4, 1), 1e-3, 40);
  EXPECT_LT(after, 0.5 * before);
  torch::NoGradGuard no_grad;
  const torch::Tensor y = net->forward(x);
  // Every inference encoder gives the same output (the two-channel head has no tap form).
  for (Encoder encoder : {Encoder::kAten, Encoder::kAtenOneDnn, Encoder::kOneDnn}) {
    SparseToDenseNet prepared = CloneNet(net);
    prepared->PrepareForInference(true, true, encoder);
    torch::InferenceMode inference;
    EXPECT_LE(MaxAbsDiff(prepared->forward(x), y), 1e-4) << int(encoder);
  }
  ModelSpec bad = spec;
  bad.modality = "d";
  EXPECT_NE(ErrorOf([&] { bad.Check(); }).find("needs modality rgbd"), std::string::npos);
}

TEST(Preprocessing, SampleDistanceIsTheNormalisedDistanceToTheNearestSample) {
  cv::Mat sparse(30, 40, CV_32F, cv::Scalar(0));
  sparse.at<float>(5, 4) = 2.f;
  sparse.at<float>(20, 30) = 3.f;
  sparse.at<float>(0, 39) = std::numeric_limits<float>::quiet_NaN();  // not a sample
  sparse.at<float>(29, 0) = -1.f;                                     // nor this
  const cv::Mat d = SampleDistance(sparse);
  ASSERT_EQ(d.type(), CV_32F);
  const double spacing = std::sqrt(30.0 * 40.0 / 2);  // two samples
  EXPECT_FLOAT_EQ(d.at<float>(5, 4), 0.f);
  EXPECT_FLOAT_EQ(d.at<float>(20, 30), 0.f);
  EXPECT_NEAR(d.at<float>(9, 7), 5.0 / spacing, 1e-4);   // 3-4-5 from (4, 5)
  EXPECT_NEAR(d.at<float>(20, 22), 8.0 / spacing, 1e-4);  // 8 px left of (30, 20)
  EXPECT_NEAR(d.at<float>(0, 39), std::hypot(9.0, 20.0) / spacing, 1e-4);
  // Capped, and the cap everywhere without samples.
  cv::Mat corner(200, 200, CV_32F, cv::Scalar(0));
  corner(cv::Rect(0, 0, 10, 10)).setTo(1.f);  // 100 samples: spacing 20 px
  const cv::Mat capped = SampleDistance(corner);
  EXPECT_NEAR(capped.at<float>(9, 49), 40.0 / 20, 1e-4);
  EXPECT_FLOAT_EQ(capped.at<float>(199, 199), ModelSpec::kSampleDistanceCap);
  const cv::Mat none = SampleDistance(cv::Mat(30, 40, CV_32F, cv::Scalar(0)));
  EXPECT_EQ(cv::countNonZero(none != ModelSpec::kSampleDistanceCap), 0);

  // In the input tensor it is the last channel; the fills stay where they were.
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv", 30, 40);
  spec.depth_prefill = "bilateral+delaunay";
  spec.predict_residual = true;
  spec.sample_distance = true;
  EXPECT_EQ(spec.InputChannels(), 6);
  const cv::Mat rgb(30, 40, CV_8UC3, cv::Scalar(90, 120, 30));
  const torch::Tensor x = MakeInputTensor(spec, rgb, sparse);
  ASSERT_EQ(x.size(1), 6);
  EXPECT_FLOAT_EQ(x[0][3][9][7].item<float>(), internal::FillBilateral(rgb, sparse).at<float>(9, 7));
  EXPECT_FLOAT_EQ(x[0][4][9][7].item<float>(), internal::FillDelaunay(sparse).at<float>(9, 7));
  EXPECT_FLOAT_EQ(x[0][5][9][7].item<float>(), d.at<float>(9, 7));
  ModelSpec rgb_only = spec;
  rgb_only.modality = "rgb";
  rgb_only.depth_prefill = "none";
  rgb_only.predict_residual = false;
  EXPECT_NE(ErrorOf([&] { rgb_only.Check(); }).find("sample_distance"), std::string::npos);
}

// Fine-tuning a model into one with the distance channel (init_weights): that
// channel's first weights start at zero, so the new net predicts exactly what
// the file's net predicts, and training can then learn to use it.
TEST(Network, ModelWithoutSampleDistanceStartsANetWithIt) {
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv", 40, 52);
  spec.depth_prefill = "bilateral+delaunay";
  spec.predict_residual = true;
  spec.decoder_skips = true;
  torch::manual_seed(5);
  SparseToDenseNet base(spec);
  RandomiseBatchNorm(*base, 6);
  {
    torch::NoGradGuard no_grad;  // a trained head: gate and correction not zero
    for (auto& p : base->named_parameters())
      if (p.key().rfind("conv3", 0) == 0 || p.key().find("skip") != std::string::npos)
        p.value().normal_(0, 0.05);
  }
  base->eval();
  const std::string dir = testing::MakeTempDir();
  SaveModelFile(dir + "/base.s2dm", base, /*fp16_storage=*/false);

  ModelSpec with = spec;
  with.sample_distance = true;
  SparseToDenseNet tuned(with);
  LoadWeightsFromModelFile(dir + "/base.s2dm", tuned);
  tuned->eval();
  const cv::Mat rgb = TwoColourRgb(), sparse = DiagonalSamples();
  torch::NoGradGuard no_grad;
  const torch::Tensor y_base = base->forward(MakeInputTensor(spec, rgb, sparse));
  const torch::Tensor y_tuned = tuned->forward(MakeInputTensor(with, rgb, sparse));
  EXPECT_LE(MaxAbsDiff(y_base, y_tuned), 1e-5);
  const torch::Tensor w = tuned->named_parameters()["conv1.weight"];
  ASSERT_EQ(w.size(1), 6);
  EXPECT_EQ(w.narrow(1, 5, 1).abs().max().item<float>(), 0.f);
  EXPECT_TRUE(torch::equal(w.narrow(1, 0, 5), base->named_parameters()["conv1.weight"]));

  // The other way round (dropping the channel) is another architecture.
  SaveModelFile(dir + "/with.s2dm", tuned, false);
  SparseToDenseNet without(spec);
  const std::string what = ErrorOf([&] { LoadWeightsFromModelFile(dir + "/with.s2dm", without); });
  EXPECT_NE(what.find("with.s2dm"), std::string::npos) << what;
  EXPECT_NE(what.find("sample_distance"), std::string::npos) << what;
}

TEST(Preprocessing, WindowMinMaxAreTheNearestAndFarthestSampleWithinOneSpacing) {
  cv::Mat sparse(40, 40, CV_32F, cv::Scalar(0));  // 4 samples: spacing 20 px, window 41x41
  sparse.at<float>(10, 10) = 1.f;
  sparse.at<float>(10, 30) = 5.f;
  sparse.at<float>(30, 10) = 3.f;
  sparse.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();  // not a sample
  sparse.at<float>(39, 0) = -2.f;                                    // nor this
  sparse.at<float>(39, 39) = 2.f;
  const cv::Mat fallback(40, 40, CV_32F, cv::Scalar(7.f));
  cv::Mat lo, hi;
  internal::FillWindowMinMax(sparse, fallback, lo, hi);
  ASSERT_EQ(lo.type(), CV_32F);
  ASSERT_EQ(hi.size(), sparse.size());
  EXPECT_FLOAT_EQ(lo.at<float>(20, 20), 1.f);  // all four within 20 px (Chebyshev)
  EXPECT_FLOAT_EQ(hi.at<float>(20, 20), 5.f);
  EXPECT_FLOAT_EQ(lo.at<float>(0, 0), 1.f);    // (10, 10) only
  EXPECT_FLOAT_EQ(hi.at<float>(0, 0), 1.f);
  EXPECT_FLOAT_EQ(lo.at<float>(39, 0), 3.f);   // (30, 10) only: -2 is no sample
  EXPECT_FLOAT_EQ(hi.at<float>(39, 0), 3.f);
  EXPECT_FLOAT_EQ(lo.at<float>(0, 39), 5.f);   // (10, 30) only
  EXPECT_FLOAT_EQ(lo.at<float>(39, 31), 2.f);  // (39, 39) only: (30, 10) is 21 columns away
  EXPECT_FLOAT_EQ(hi.at<float>(39, 31), 2.f);
  // A pixel with no sample in its window takes the fallback.
  cv::Mat one(100, 100, CV_32F, cv::Scalar(0));
  one.at<float>(5, 5) = 4.f;  // spacing 100 px: everything is covered
  cv::Mat corner(100, 100, CV_32F, cv::Scalar(0));
  corner(cv::Rect(0, 0, 10, 10)).setTo(2.f);  // 100 samples: spacing 10 px
  const cv::Mat fallback100(100, 100, CV_32F, cv::Scalar(7.f));
  internal::FillWindowMinMax(one, fallback100, lo, hi);
  EXPECT_FLOAT_EQ(lo.at<float>(99, 99), 4.f);
  internal::FillWindowMinMax(corner, fallback100, lo, hi);
  EXPECT_FLOAT_EQ(lo.at<float>(19, 19), 2.f);  // 10 px from (9, 9)
  EXPECT_FLOAT_EQ(hi.at<float>(20, 20), 7.f);  // 11 px: outside every window
  EXPECT_FLOAT_EQ(lo.at<float>(99, 99), 7.f);
}

// The four-fill net (depth_prefill bilateral+delaunay+minmax): its input holds
// the four fills, an untrained net is their softmax blend with the min / max
// logits at -kMinMaxLogitOffset, a gated pair's model file starts it close to
// that model, and it learns to snap to the background.
TEST(Network, FourFillNetStartsNearTheGatedPairAndLearnsToSnapToAFill) {
  ModelSpec pair = SmallSpec(18, "upproj", "rgbd", "conv", 40, 52);
  pair.depth_prefill = "bilateral+delaunay";
  pair.predict_residual = true;
  pair.decoder_skips = true;
  ModelSpec spec = pair;
  spec.depth_prefill = "bilateral+delaunay+minmax";
  EXPECT_EQ(spec.InputChannels(), 7);
  const cv::Mat rgb = TwoColourRgb(), sparse = DiagonalSamples();
  const torch::Tensor x = MakeInputTensor(spec, rgb, sparse);
  cv::Mat lo, hi;
  internal::FillWindowMinMax(sparse, internal::FillDelaunay(sparse), lo, hi);
  EXPECT_FLOAT_EQ(x[0][3][9][7].item<float>(), internal::FillBilateral(rgb, sparse).at<float>(9, 7));
  EXPECT_FLOAT_EQ(x[0][4][9][7].item<float>(), internal::FillDelaunay(sparse).at<float>(9, 7));
  EXPECT_FLOAT_EQ(x[0][5][9][7].item<float>(), lo.at<float>(9, 7));
  EXPECT_FLOAT_EQ(x[0][6][9][7].item<float>(), hi.at<float>(9, 7));
  ASSERT_GT(cv::norm(lo, hi, cv::NORM_INF), 0.4);  // the test needs them to differ

  torch::manual_seed(3);
  SparseToDenseNet fresh(spec);
  fresh->eval();
  torch::NoGradGuard no_grad;
  const double w = std::exp(-double(ModelSpec::kMinMaxLogitOffset));  // each min / max weight, unnormalised
  const torch::Tensor blend =
      (x.narrow(1, 3, 1) + x.narrow(1, 4, 1) + w * (x.narrow(1, 5, 1) + x.narrow(1, 6, 1))) /
      (2 + 2 * w);
  EXPECT_LE(MaxAbsDiff(fresh->forward(x), blend), 1e-5);

  // From a trained gated pair: the same up to the small min / max weights.
  torch::manual_seed(5);
  SparseToDenseNet base(pair);
  RandomiseBatchNorm(*base, 6);
  for (auto& p : base->named_parameters())
    if (p.key().rfind("conv3", 0) == 0 || p.key().find("skip") != std::string::npos)
      p.value().normal_(0, 0.05);
  base->eval();
  const std::string dir = testing::MakeTempDir();
  SaveModelFile(dir + "/pair.s2dm", base, /*fp16_storage=*/false);
  SparseToDenseNet tuned(spec);
  LoadWeightsFromModelFile(dir + "/pair.s2dm", tuned);
  tuned->eval();
  const torch::Tensor y_base = base->forward(MakeInputTensor(pair, rgb, sparse));
  const torch::Tensor y_tuned = tuned->forward(x);
  // |tuned - base| <= both small weights times the largest distance to min or max.
  const double spread = std::max(cv::norm(lo, cv::NORM_INF), cv::norm(hi, cv::NORM_INF)) + 1;
  EXPECT_LE(MaxAbsDiff(y_base, y_tuned), 2 * w / (1 + 2 * w) * spread);
  EXPECT_GT(MaxAbsDiff(y_base, y_tuned), 1e-4);  // the new fills do take part
  const torch::Tensor w1 = tuned->named_parameters()["conv1.weight"];
  ASSERT_EQ(w1.size(1), 7);
  EXPECT_TRUE(torch::equal(w1.narrow(1, 0, 5), base->named_parameters()["conv1.weight"]));
  EXPECT_EQ(w1.narrow(1, 5, 2).abs().max().item<float>(), 0.f);
  const torch::Tensor head = tuned->named_parameters()["conv3.weight"];
  ASSERT_EQ(head.size(0), 4);
  EXPECT_EQ(head.narrow(0, 2, 2).abs().max().item<float>(), 0.f);

  // Trained towards the window max, the output moves to it.
  const auto [before, after] = FitHeadTo(tuned, x, x.narrow(1, 6, 1), 1e-2, 60);
  EXPECT_LT(after, 0.5 * before);
}

// normalise_depth_to: depth s times farther in, depth s times farther out,
// in training mode and after inference preparation; without it a trained
// net is not scale-equivariant (so the check can fail).
TEST(Network, NormalisedDepthMakesTheNetScaleEquivariant) {
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv", 40, 52);
  spec.depth_prefill = "bilateral+delaunay+minmax";
  spec.predict_residual = true;
  spec.decoder_skips = true;
  spec.sample_distance = true;
  const cv::Mat rgb = TwoColourRgb(), sparse = DiagonalSamples();
  const torch::Tensor x = MakeInputTensor(spec, rgb, sparse);
  torch::Tensor far = x.clone();
  far.narrow(1, 3, 4).mul_(2.5);  // the four depth channels; sample distance is unitless
  const auto output_ratio = [&](SparseToDenseNet& net) {
    torch::NoGradGuard no_grad;
    return MaxAbsDiff(net->forward(far), 2.5 * net->forward(x)) /
           net->forward(x).abs().max().item<double>();
  };
  const auto trained = [&](const ModelSpec& s) {
    torch::manual_seed(11);
    SparseToDenseNet net(s);
    RandomiseBatchNorm(*net, 12);
    torch::NoGradGuard no_grad;
    for (auto& p : net->named_parameters())
      if (p.key().rfind("conv3", 0) == 0) p.value().normal_(0, 0.05);
    net->eval();
    return net;
  };
  SparseToDenseNet absolute = trained(spec);
  EXPECT_GT(output_ratio(absolute), 1e-2);

  spec.normalise_depth_to = 2.0;
  SparseToDenseNet relative = trained(spec);
  EXPECT_LT(output_ratio(relative), 1e-5);
  relative->PrepareForInference(/*fold_batchnorm=*/true, /*fast_upproj=*/true);
  EXPECT_LT(output_ratio(relative), 1e-4);

  // The spec text keeps the field, checks it, and older files default to off.
  EXPECT_EQ(ModelSpecFromText(ModelSpecToText(spec), "t").normalise_depth_to, 2.0);
  ModelSpec bad = spec;
  bad.normalise_depth_to = -1;
  EXPECT_NE(ErrorOf([&] { bad.Check(); }).find("normalise_depth_to"), std::string::npos);
  bad = SmallSpec(18, "upproj", "rgb", "conv");
  bad.normalise_depth_to = 2.0;
  EXPECT_NE(ErrorOf([&] { bad.Check(); }).find("normalise_depth_to"), std::string::npos);
}

TEST(Preprocessing, PrefilledDepthChannelIsTheClassicalFill) {
  ModelSpec spec = SmallSpec(18, "upproj", "d", "conv", 20, 30);
  cv::Mat sparse(20, 30, CV_32F, cv::Scalar(0));
  sparse.at<float>(2, 2) = 1.f;
  sparse.at<float>(2, 27) = 1.f;
  sparse.at<float>(17, 2) = 2.f;
  sparse.at<float>(17, 27) = 2.f;
  spec.depth_prefill = "delaunay";
  torch::Tensor t = MakeInputTensor(spec, cv::Mat(), sparse);
  auto a = t.accessor<float, 4>();
  EXPECT_FLOAT_EQ(a[0][0][2][2], 1.f);     // samples keep their value
  EXPECT_FLOAT_EQ(a[0][0][17][27], 2.f);
  // Inverse depth is linear between rows 2 and 17: halfway 1 / 0.75.
  EXPECT_NEAR(a[0][0][9][15], 1.f / (1.f - 0.5f * 7.f / 15.f), 1e-4);
  EXPECT_GT(a[0][0][0][0], 0.f);           // nearest outside the hull: dense
  // Image-guided: the depth channel is exactly the joint bilateral fill.
  ModelSpec rgbd = SmallSpec(18, "upproj", "rgbd", "conv", 20, 30);
  rgbd.depth_prefill = "bilateral";
  cv::Mat rgb(20, 30, CV_8UC3, cv::Scalar(40, 40, 40));
  rgb(cv::Rect(15, 0, 15, 20)).setTo(cv::Scalar(200, 180, 20));
  const cv::Mat bilateral = internal::FillBilateral(rgb, sparse);
  const torch::Tensor g = MakeInputTensor(rgbd, rgb, sparse);
  auto c = g.accessor<float, 4>();
  for (int y = 0; y < 20; y += 3) {
    for (int x = 0; x < 30; x += 4) EXPECT_FLOAT_EQ(c[0][3][y][x], bilateral.at<float>(y, x));
  }
  spec.depth_prefill = "nearest";
  const torch::Tensor n = MakeInputTensor(spec, cv::Mat(), sparse);
  auto b = n.accessor<float, 4>();
  EXPECT_FLOAT_EQ(b[0][0][4][4], 1.f);
  EXPECT_FLOAT_EQ(b[0][0][19][29], 2.f);
}

TEST(ModelSpecText, PrefillFieldsAreCheckedAndOptionalInOlderFiles) {
  ModelSpec spec;
  spec.depth_prefill = "delaunay";
  spec.predict_residual = true;
  const ModelSpec back = ModelSpecFromText(ModelSpecToText(spec), "x");
  EXPECT_EQ(back.depth_prefill, "delaunay");
  EXPECT_TRUE(back.predict_residual);
  // A file written before these fields existed loads with the paper's input.
  std::string old_text;
  std::istringstream lines(ModelSpecToText(ModelSpec()));
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("depth_prefill", 0) != 0 && line.rfind("predict_residual", 0) != 0 &&
        line.rfind("decoder_skips", 0) != 0 && line.rfind("sample_distance", 0) != 0 &&
        line.rfind("normalise_depth_to", 0) != 0) {
      old_text += line + "\n";
    }
  }
  const ModelSpec old = ModelSpecFromText(old_text, "old.s2dm");
  EXPECT_EQ(old.depth_prefill, "none");
  EXPECT_FALSE(old.predict_residual);
  EXPECT_FALSE(old.decoder_skips);
  EXPECT_FALSE(old.sample_distance);
  EXPECT_EQ(old.normalise_depth_to, 0);
  ModelSpec bad;
  bad.predict_residual = true;
  EXPECT_NE(ErrorOf([&] { bad.Check(); }).find("predict_residual"), std::string::npos);
  bad = ModelSpec();
  bad.modality = "rgb";
  bad.depth_prefill = "nearest";
  EXPECT_NE(ErrorOf([&] { bad.Check(); }).find("depth_prefill"), std::string::npos);
  bad.depth_prefill = "cubic";
  EXPECT_NE(ErrorOf([&] { bad.Check(); })
                .find("none, nearest, delaunay, bilateral, bilateral+delaunay or "
                      "bilateral+delaunay+minmax"),
            std::string::npos);
  bad.modality = "d";
  bad.depth_prefill = "bilateral";  // guided by the image it does not have
  EXPECT_NE(ErrorOf([&] { bad.Check(); }).find("needs modality rgbd"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ModelSpecFromText(ModelSpecToText(spec) + "x: 1\n", "m"); })
                .find("unknown spec field"),
            std::string::npos);
  std::string yes_text = ModelSpecToText(spec);
  yes_text.replace(yes_text.find("predict_residual: true"), 22, "predict_residual: yes");
  EXPECT_NE(ErrorOf([&] { ModelSpecFromText(yes_text, "m"); }).find("not true or false"),
            std::string::npos);
}

// ---------------------------------------------------------------- authors' weights

std::vector<float> ReadFloats(const std::string& path, size_t n) {
  std::ifstream f(path, std::ios::binary);
  std::vector<float> v(n);
  f.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * 4));
  EXPECT_TRUE(f.good()) << path;
  return v;
}

TEST(AuthorsWeights, PythonModelAndOursAgree) {
  if (!PythonTorchAvailable()) GTEST_SKIP() << kPython << " with torch is not installed";
  const std::string dir = testing::MakeTempDir();
  const std::string command = std::string(kPython) + " " + testing::SourceDir() +
                              "/tests/densify/make_authors_fixture.py " + testing::SourceDir() +
                              " " + dir;
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream manifest(dir + "/cases.txt");
  std::string line;
  int cases = 0;
  while (std::getline(manifest, line)) {
    std::istringstream in(line);
    std::string name, decoder, modality, first_layer;
    int layers, h, w;
    ASSERT_TRUE(in >> name >> layers >> decoder >> modality >> first_layer >> h >> w) << line;
    SCOPED_TRACE(line);
    SparseToDenseNet net = LoadModelFile(dir + "/" + name + ".s2dm");
    const ModelSpec& spec = net->spec();
    EXPECT_EQ(spec.encoder_layers, layers);
    EXPECT_EQ(spec.decoder, decoder);
    EXPECT_EQ(spec.modality, modality);
    EXPECT_EQ(spec.first_layer, first_layer);
    EXPECT_EQ(spec.output_height, h);
    EXPECT_EQ(spec.rgb_std[0], 1.0);  // the authors feed RGB / 255 without normalisation
    const int64_t c = spec.InputChannels();
    std::vector<float> input = ReadFloats(dir + "/" + name + "_input.bin", size_t(c * h * w));
    std::vector<float> expected = ReadFloats(dir + "/" + name + "_output.bin", size_t(h * w));
    torch::Tensor x = torch::from_blob(input.data(), {1, c, h, w}).clone();
    torch::Tensor y_expected = torch::from_blob(expected.data(), {1, 1, h, w}).clone();
    torch::NoGradGuard no_grad;
    torch::Tensor y = net->forward(x);
    ASSERT_EQ(y.sizes(), y_expected.sizes());
    ASSERT_GT(y_expected.abs().max().item<double>(), 1e-2);
    EXPECT_LE(MaxAbsDiff(y, y_expected), 1e-4);
    net->PrepareForInference(true, true);
    EXPECT_LE(MaxAbsDiff(net->forward(x), y_expected), 1e-4) << "folded + fast";
    ++cases;
  }
  EXPECT_EQ(cases, 4);
  std::filesystem::remove_all(dir);  // ~100 MB of models
}

// ---------------------------------------------------------------- model file

// One saved ResNet-18 UpProj RGBd (random BN statistics) shared by the tests.
class ModelFileTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = testing::MakeTempDir();
    path_ = dir_ + "/model.s2dm";
    torch::manual_seed(11);
    net_ = SparseToDenseNet(SmallSpec(18, "upproj", "rgbd", "conv"));
    RandomiseBatchNorm(*net_, 12);
    net_->eval();
    SaveModelFile(path_, net_, false, "unit test notes");
  }
  static void TearDownTestSuite() {
    net_ = SparseToDenseNet(nullptr);
    std::filesystem::remove_all(dir_);
  }
  std::string ReadBytes() {
    std::ifstream f(path_, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  }
  void WriteBytes(const std::string& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
  }
  static std::string dir_, path_;
  static SparseToDenseNet net_;
};
std::string ModelFileTest::dir_, ModelFileTest::path_;
SparseToDenseNet ModelFileTest::net_{nullptr};

TEST_F(ModelFileTest, RoundTripF32IsExact) {
  ModelFile file = ReadModelFile(path_);
  EXPECT_EQ(file.format_version, kModelFileVersion);
  EXPECT_EQ(file.notes, "unit test notes");
  EXPECT_EQ(ModelSpecToText(file.spec), ModelSpecToText(net_->spec()));
  SparseToDenseNet loaded = LoadModelFile(path_);
  auto original = net_->named_parameters();
  size_t compared = 0;
  for (const auto& p : loaded->named_parameters()) {
    EXPECT_TRUE(torch::equal(p.value(), original[p.key()])) << p.key();
    ++compared;
  }
  auto buffers = net_->named_buffers();
  for (const auto& b : loaded->named_buffers()) {
    if (b.key().find("num_batches_tracked") != std::string::npos) continue;
    EXPECT_TRUE(torch::equal(b.value(), buffers[b.key()])) << b.key();
  }
  EXPECT_GT(compared, 60u);
  torch::NoGradGuard no_grad;
  torch::Tensor x = RandomInput(net_->spec(), 1, 40, 52);
  EXPECT_TRUE(torch::equal(loaded->forward(x), net_->forward(x)));
}

TEST_F(ModelFileTest, RoundTripF16WithinTolerance) {
  const std::string half = dir_ + "/half.s2dm";
  SaveModelFile(half, net_, true);
  std::ifstream a(path_, std::ios::binary | std::ios::ate), b(half, std::ios::binary | std::ios::ate);
  EXPECT_LT(double(b.tellg()), 0.51 * double(a.tellg()));
  SparseToDenseNet loaded = LoadModelFile(half);
  auto original = net_->named_parameters();
  for (const auto& p : loaded->named_parameters()) {
    const torch::Tensor& o = original[p.key()];
    // Half precision: relative error <= 2^-11, plus subnormal slack.
    EXPECT_LE((p.value() - o).abs().max().item<double>(),
              o.abs().max().item<double>() / 2048 + 1e-7)
        << p.key();
  }
  torch::NoGradGuard no_grad;
  torch::Tensor x = RandomInput(net_->spec(), 1, 40, 52);
  const torch::Tensor y = net_->forward(x);
  EXPECT_LE(MaxAbsDiff(loaded->forward(x), y), 0.02 * y.abs().max().item<double>());
}

TEST_F(ModelFileTest, MissingFileNamesThePath) {
  const std::string missing = dir_ + "/nope.s2dm";
  EXPECT_NE(ErrorOf([&] { LoadModelFile(missing); }).find(missing), std::string::npos);
}

TEST_F(ModelFileTest, NotAModelFile) {
  const std::string other = dir_ + "/other.pt";
  WriteBytes(other, "PK\x03\x04 this is a zip / TorchScript archive");
  const std::string e = ErrorOf([&] { LoadModelFile(other); });
  EXPECT_NE(e.find(other), std::string::npos) << e;
  EXPECT_NE(e.find("not an s2d model file"), std::string::npos) << e;
}

TEST_F(ModelFileTest, TruncatedFile) {
  const std::string bytes = ReadBytes();
  for (size_t keep : {size_t(10), size_t(40), bytes.size() / 2, bytes.size() - 3}) {
    const std::string cut = dir_ + "/cut.s2dm";
    WriteBytes(cut, bytes.substr(0, keep));
    const std::string e = ErrorOf([&] { LoadModelFile(cut); });
    EXPECT_NE(e.find(cut), std::string::npos) << e;
    EXPECT_TRUE(e.find("truncated") != std::string::npos || e.find("corrupt") != std::string::npos)
        << "kept " << keep << " bytes: " << e;
  }
}

TEST_F(ModelFileTest, WrongVersion) {
  std::string bytes = ReadBytes();
  bytes[8] = 3;  // u32 version right after the 8-byte magic
  const std::string v3 = dir_ + "/v3.s2dm";
  WriteBytes(v3, bytes);
  const std::string e = ErrorOf([&] { LoadModelFile(v3); });
  EXPECT_NE(e.find(v3 + ": format version 3, this build reads 1 and 2"), std::string::npos) << e;
}

// One flipped bit anywhere (magic excepted: that is "not a model file") is
// caught by the checksum before the spec or a tensor is parsed. Without it, 8
// of 8 files with 50 flips in the weights loaded and ran.
TEST_F(ModelFileTest, FlippedBitAnywhereIsCorrupted) {
  const std::string bytes = ReadBytes();
  ASSERT_EQ(bytes[8], char(2));
  const std::string flipped = dir_ + "/flipped.s2dm";
  for (size_t at : {size_t(14), size_t(40), size_t(200), bytes.size() / 2,
                    bytes.size() - 20, bytes.size() - 9, bytes.size() - 1}) {
    std::string b = bytes;
    b[at] ^= 0x10;
    WriteBytes(flipped, b);
    const std::string e = ErrorOf([&] { LoadModelFile(flipped); });
    EXPECT_NE(e.find(flipped + ": "), std::string::npos) << "byte " << at << ": " << e;
    EXPECT_NE(e.find("corrupt"), std::string::npos) << "byte " << at << ": " << e;
  }
  std::string b = bytes;
  b[bytes.size() / 2] ^= 0x10;
  WriteBytes(flipped, b);
  const std::string e = ErrorOf([&] { ReadModelFile(flipped); });
  EXPECT_NE(e.find(flipped + ": corrupted: checksum mismatch"), std::string::npos) << e;
}

// Format 1 (no checksum) still loads: the same bytes without the trailer.
TEST_F(ModelFileTest, FormatOneStillLoads) {
  std::string bytes = ReadBytes();
  bytes[8] = 1;
  bytes.resize(bytes.size() - 4);
  const std::string v1 = dir_ + "/v1.s2dm";
  WriteBytes(v1, bytes);
  const ModelFile a = ReadModelFile(v1), b = ReadModelFile(path_);
  EXPECT_EQ(a.format_version, 1u);
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (size_t i = 0; i < a.tensors.size(); ++i) EXPECT_EQ(a.tensors[i].values, b.tensors[i].values);
  // ... and a format-1 file with a trailer is corrupt, not silently accepted.
  WriteBytes(v1, bytes + "abcd");
  EXPECT_NE(ErrorOf([&] { ReadModelFile(v1); }).find("corrupt"), std::string::npos);
}

// Found by fuzzing: shape sizes whose product overflows int64 (2^32 x 2^32)
// wrapped to a small count and passed the size check.
TEST(ModelFileShapes, OverflowingShapeIsCorrupt) {
  std::string b("S2DMODEL", 8);
  auto u32 = [&](uint32_t v) { b.append(reinterpret_cast<const char*>(&v), 4); };
  auto str = [&](const std::string& t) { u32(uint32_t(t.size())), b += t; };
  u32(1);  // format 1: no checksum to get past
  str(ModelSpecToText(ModelSpec()));
  str("");
  u32(1);
  str("conv1.weight");
  b += char(1), b += char(2);  // f32, 2 dims
  for (int i = 0; i < 2; ++i) {
    const int64_t d = int64_t(1) << 32;
    b.append(reinterpret_cast<const char*>(&d), 8);
  }
  b += std::string("S2DEND\0\0", 8);
  const std::string path = testing::MakeTempDir() + "/overflow.s2dm";
  std::ofstream(path, std::ios::binary) << b;
  const std::string e = ErrorOf([&] { ReadModelFile(path); });
  EXPECT_NE(e.find(path + ": tensor conv1.weight has a corrupt shape"), std::string::npos) << e;
}

TEST(ShippedModels, CarryTheChecksum) {
  size_t checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::SourceDir() + "/models")) {
    if (entry.path().extension() != ".s2dm") continue;
    EXPECT_EQ(ReadModelFile(entry.path().string()).format_version, 2u) << entry.path();
    ++checked;
  }
  EXPECT_GE(checked, 1u);
}

TEST_F(ModelFileTest, OtherArchitectureSaysWhatDiffers) {
  ModelFile file = ReadModelFile(path_);
  // Spec claims RGB, weights are RGBd.
  ModelFile rgb = file;
  rgb.spec.modality = "rgb";
  const std::string p1 = dir_ + "/rgb.s2dm";
  WriteModelFile(p1, rgb, false);
  std::string e = ErrorOf([&] { LoadModelFile(p1); });
  EXPECT_NE(e.find(p1 + ": tensor conv1.weight has shape [64, 4, 7, 7] but the network "
                        "(encoder_layers=18, first_layer=conv, decoder=upproj, modality=rgb) "
                        "expects [64, 3, 7, 7]"),
            std::string::npos)
      << e;
  // Spec claims another decoder: its tensors are missing.
  ModelFile deconv = file;
  deconv.spec.decoder = "deconv3";
  const std::string p2 = dir_ + "/deconv.s2dm";
  WriteModelFile(p2, deconv, false);
  e = ErrorOf([&] { LoadModelFile(p2); });
  EXPECT_NE(e.find("tensor decoder.layer1.deconv3.weight [256, 128, 3, 3] is missing"),
            std::string::npos)
      << e;
  // An extra tensor the network does not have.
  ModelFile extra = file;
  extra.tensors.push_back({"fc.weight", {2}, {1.f, 2.f}});
  const std::string p3 = dir_ + "/extra.s2dm";
  WriteModelFile(p3, extra, false);
  e = ErrorOf([&] { LoadModelFile(p3); });
  EXPECT_NE(e.find("tensor fc.weight [2] is not part of the network"), std::string::npos) << e;
  // A spec field out of range names the field.
  ModelFile bad = file;
  bad.spec.encoder_layers = 19;
  const std::string p4 = dir_ + "/bad.s2dm";
  WriteModelFile(p4, bad, false);
  e = ErrorOf([&] { LoadModelFile(p4); });
  EXPECT_NE(e.find(p4), std::string::npos) << e;
  EXPECT_NE(e.find("encoder_layers = 19"), std::string::npos) << e;
}

TEST(ModelSpecText, RoundTripAndUnknownKeys) {
  ModelSpec spec = SmallSpec(34, "deconv2", "d", "chandrop");
  spec.rgb_mean = {0.1, 0.2, 1.0 / 3};
  spec.depth_scale = 0.1;
  const ModelSpec back = ModelSpecFromText(ModelSpecToText(spec), "x");
  EXPECT_EQ(ModelSpecToText(back), ModelSpecToText(spec));
  EXPECT_EQ(back.rgb_mean[2], 1.0 / 3);
  EXPECT_NE(ErrorOf([&] {
              ModelSpecFromText(ModelSpecToText(spec) + "colour: blue\n", "m.s2dm");
            }).find("m.s2dm: unknown spec field 'colour'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ModelSpecFromText("modality: rgb\n", "m.s2dm"); }).find("lacks field"),
            std::string::npos);
  // An integer field far beyond int (found by the model_file fuzzer under UBSan).
  std::string huge = ModelSpecToText(spec);
  huge.replace(huge.find("encoder_layers: 34"), 18, "encoder_layers: 1e30");
  EXPECT_NE(ErrorOf([&] { ModelSpecFromText(huge, "m.s2dm"); }).find("encoder_layers = '1e30' is not an integer"),
            std::string::npos);
}

// ---------------------------------------------------------------- preprocessing

TEST(Preprocessing, MakeInputTensorNormalisesAndOrdersChannels) {
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv", 4, 5);
  spec.depth_scale = 10;
  cv::Mat rgb(4, 5, CV_8UC3, cv::Scalar(0, 0, 0));
  rgb.at<cv::Vec3b>(2, 3) = cv::Vec3b(255, 128, 0);  // R, G, B
  cv::Mat sparse(4, 5, CV_32F, cv::Scalar(0));
  sparse.at<float>(1, 4) = 2.5f;
  torch::Tensor t = MakeInputTensor(spec, rgb, sparse);
  ASSERT_EQ(t.sizes(), torch::IntArrayRef({1, 4, 4, 5}));
  auto a = t.accessor<float, 4>();
  EXPECT_NEAR(a[0][0][2][3], (1.0 - 0.485) / 0.229, 1e-5);
  EXPECT_NEAR(a[0][1][2][3], (128 / 255.0 - 0.456) / 0.224, 1e-5);
  EXPECT_NEAR(a[0][2][2][3], (0 - 0.406) / 0.225, 1e-5);
  EXPECT_NEAR(a[0][0][0][0], -0.485 / 0.229, 1e-5);
  EXPECT_FLOAT_EQ(a[0][3][1][4], 25.f);
  EXPECT_FLOAT_EQ(a[0][3][0][0], 0.f);
  // Wrong type / size -> s2d::Error.
  EXPECT_NE(ErrorOf([&] { MakeInputTensor(spec, cv::Mat(4, 5, CV_8UC1), sparse); }).find("CV_8UC3"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { MakeInputTensor(spec, rgb, cv::Mat(3, 5, CV_32F)); }).find("sparse"),
            std::string::npos);
}

TEST(Preprocessing, PrepareFrameResizesCropsAndKeepsSamples) {
  ModelSpec spec;  // 480x640 -> 240x320 -> centre crop 228x304
  cv::Mat rgb(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::Mat sparse(480, 640, CV_32F, cv::Scalar(0));
  std::mt19937 rng(4);
  int inside = 0;
  for (int i = 0; i < 300; ++i) {
    const int y = int(rng() % 240) * 2, x = int(rng() % 320) * 2;  // distinct resized pixels
    if (sparse.at<float>(y, x) > 0) continue;
    sparse.at<float>(y, x) = 1.0f + float(i);
    const int ry = y / 2, rx = x / 2;
    if (ry >= 6 && ry < 234 && rx >= 8 && rx < 312) ++inside;
  }
  NetworkInput in = PrepareFrame(spec, rgb, sparse);
  EXPECT_EQ(in.crop, cv::Rect(8, 6, 304, 228));
  EXPECT_DOUBLE_EQ(in.scale, 0.5);
  EXPECT_EQ(in.rgb.size(), cv::Size(304, 228));
  EXPECT_EQ(in.rgb.at<cv::Vec3b>(100, 100), cv::Vec3b(10, 20, 30));
  EXPECT_EQ(cv::countNonZero(in.sparse_m), inside);
  // A narrow frame is enlarged until the crop fits.
  NetworkInput narrow = PrepareFrame(spec, cv::Mat(480, 400, CV_8UC3, cv::Scalar(0)), cv::Mat());
  EXPECT_EQ(narrow.rgb.size(), cv::Size(304, 228));
  EXPECT_DOUBLE_EQ(narrow.scale, 304.0 / 400);
}

// ---------------------------------------------------------------- backends

TEST(CnnBackend, PredictsAtInputResolutionAndMatchesTheNetwork) {
  const std::string dir = testing::MakeTempDir();
  const std::string path = dir + "/small.s2dm";
  ModelSpec spec = SmallSpec(18, "upproj", "rgbd", "conv", 48, 64);
  torch::manual_seed(21);
  SparseToDenseNet net(spec);
  RandomiseBatchNorm(*net, 22);
  // Frame height == resize_height: the network sees the whole frame as is.
  cv::Mat rgb(48, 70, CV_8UC3), sparse(48, 70, CV_32F, cv::Scalar(0));
  cv::randu(rgb, 0, 255);
  cv::RNG rng(3);
  for (int i = 0; i < 60; ++i) sparse.at<float>(rng.uniform(0, 48), rng.uniform(0, 70)) = rng.uniform(0.5f, 5.f);
  ScaleOutput(net, MakeInputTensor(spec, rgb, sparse));
  net->eval();
  SaveModelFile(path, net, false);

  DepthPredictorOptions options;
  options.backend = "cnn";
  options.model_path = path;
  options.num_threads = 2;
  auto predictor = DepthPredictor::Create(options);
  std::filesystem::remove_all(dir);  // loaded; 64 MB
  EXPECT_EQ(predictor->Name(), "cnn");
  EXPECT_TRUE(predictor->NeedsRgb());

  cv::Mat depth = predictor->PredictDepth(rgb, sparse);
  ASSERT_EQ(depth.size(), rgb.size());
  ASSERT_EQ(depth.type(), CV_32F);
  torch::NoGradGuard no_grad;
  torch::Tensor expected = net->Forward(MakeInputTensor(spec, rgb, sparse), 48, 70);
  cv::Mat expected_mat(48, 70, CV_32F, expected.data_ptr<float>());
  EXPECT_LE(cv::norm(depth, expected_mat, cv::NORM_INF), 1e-4);

  // Another size: resized inside, returned at the input size, finite.
  cv::Mat rgb2, sparse2(97, 131, CV_32F, cv::Scalar(0));
  cv::resize(rgb, rgb2, cv::Size(131, 97));
  sparse2.at<float>(50, 60) = 2.f;
  cv::Mat depth2 = predictor->PredictDepth(rgb2, sparse2);
  EXPECT_EQ(depth2.size(), cv::Size(131, 97));
  EXPECT_TRUE(cv::checkRange(depth2));

  // Missing RGB for an RGBd model is refused clearly.
  EXPECT_NE(ErrorOf([&] { predictor->PredictDepth(cv::Mat(), sparse); }).find("RGB"),
            std::string::npos);
}

TEST(CnnBackend, BadModelPathIsAnError) {
  DepthPredictorOptions options;
  options.backend = "cnn";
  options.model_path = testing::MakeTempDir() + "/missing.s2dm";
  EXPECT_NE(ErrorOf([&] { DepthPredictor::Create(options); }).find(options.model_path),
            std::string::npos);
  options.model_path = "";
  EXPECT_NE(ErrorOf([&] { DepthPredictor::Create(options); }).find("no model file"),
            std::string::npos);
}

TEST(TorchScriptBackend, RunsTracedModulesWithEitherInputContract) {
  if (!PythonTorchAvailable()) GTEST_SKIP() << kPython << " with torch is not installed";
  const std::string dir = testing::MakeTempDir();
  // depth = sparse + mean(rgb) (+ returned at half resolution for the one-input module).
  const std::string script = dir + "/make.py";
  std::ofstream(script) << "import sys, torch\n"
                           "class Two(torch.nn.Module):\n"
                           "    def forward(self, rgb, sparse):\n"
                           "        return sparse + rgb.mean(1, keepdim=True)\n"
                           "class One(torch.nn.Module):\n"
                           "    def forward(self, x):\n"
                           "        return (x[:, 3:4] + x[:, 0:3].mean(1, keepdim=True))\n"
                           "torch.jit.script(Two()).save(sys.argv[1] + '/two.pt')\n"
                           "torch.jit.script(One()).save(sys.argv[1] + '/one.pt')\n";
  ASSERT_EQ(std::system((std::string(kPython) + " " + script + " " + dir).c_str()), 0);
  cv::Mat rgb(30, 40, CV_8UC3), sparse(30, 40, CV_32F, cv::Scalar(0));
  cv::randu(rgb, 0, 255);
  sparse.at<float>(10, 20) = 3.f;
  cv::Mat expected(30, 40, CV_32F);
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x) {
      const cv::Vec3b p = rgb.at<cv::Vec3b>(y, x);
      expected.at<float>(y, x) = sparse.at<float>(y, x) + (p[0] + p[1] + p[2]) / (3 * 255.f);
    }
  }
  for (const char* file : {"two.pt", "one.pt"}) {
    DepthPredictorOptions options;
    options.backend = "torchscript";
    options.model_path = dir + "/" + file;
    auto predictor = DepthPredictor::Create(options);
    cv::Mat depth = predictor->PredictDepth(rgb, sparse);
    ASSERT_EQ(depth.size(), rgb.size()) << file;
    EXPECT_LE(cv::norm(depth, expected, cv::NORM_INF), 1e-5) << file;
  }
  // An s2d model file is not TorchScript.
  DepthPredictorOptions options;
  options.backend = "torchscript";
  options.model_path = dir + "/make.py";
  const std::string e = ErrorOf([&] { DepthPredictor::Create(options); });
  EXPECT_NE(e.find(options.model_path + ": cannot load as a TorchScript module"), std::string::npos)
      << e;
}

}  // namespace
}  // namespace s2d::net
