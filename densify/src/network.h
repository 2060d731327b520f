#pragma once
// Sparse-to-Dense network (Ma & Karaman 2018) in LibTorch. Internal header:
// LibTorch must stay out of public headers. Parameter names follow the
// authors' PyTorch code (torchvision ResNet names + decoder names in
// github.com/fangchangma/sparse-to-dense.pytorch) so their checkpoints convert 1:1.
#include <torch/torch.h>

#include <opencv2/core.hpp>
#include <string>

#include "s2d/densify/model_spec.h"

namespace s2d::net {

class SparseToDenseNetImpl : public torch::nn::Module {
 public:
  explicit SparseToDenseNetImpl(const ModelSpec& spec);
  // x: N x C x H x W float32, C = spec.InputChannels(): normalised RGB
  // channels first, then depth in network units: the samples (0 = none), or
  // their classical fill(s) when spec.depth_prefill says so (MakeInputTensor).
  // Returns N x 1 x output_height x output_width.
  torch::Tensor forward(torch::Tensor x);
  // Same with another upsampling target (any input size works: the encoder
  // rounds up, the head upsamples to the requested size).
  torch::Tensor Forward(torch::Tensor x, int64_t output_height, int64_t output_width);
  const ModelSpec& spec() const { return spec_; }
  // How a folded encoder runs: LibTorch's convs on NCHW tensors, on
  // LibTorch's oneDNN tensors, or as our own oneDNN primitives (Winograd 3x3,
  // fused ReLU and residual adds). Other than the default only to time the
  // difference (s2d_bench_inference).
  enum class InferenceEncoder { kAten, kAtenOneDnn, kOneDnn };
  // Inference speed-ups: fold BN into convs, switch UpProj to the fast
  // 4-conv form, run the folded encoder as `encoder` says; output unchanged
  // (<= 1e-4). Puts the net in eval mode. Irreversible for training (folded
  // BN is gone); parameters keep names.
  void PrepareForInference(bool fold_batchnorm, bool fast_upproj,
                           InferenceEncoder encoder = InferenceEncoder::kOneDnn);
  // Training with the fast up-projection: same parameters and output as
  // unpool + 5x5, less work; gradients flow to the 5x5 weights.
  void UseFastUpprojForTraining();

 private:
  // The layers and the head on depth as given (Forward divides it by each
  // frame's scale first when spec.normalise_depth_to is set).
  torch::Tensor ForwardLayers(torch::Tensor x, int64_t output_height, int64_t output_width);
  // N x 1 x 1 x 1: each image's depth mean / normalise_depth_to (1 where it has no depth).
  torch::Tensor DepthNormalisation(const torch::Tensor& x) const;
  ModelSpec spec_;
  struct Impl;  // layer bookkeeping, defined in network.cc
  std::shared_ptr<Impl> impl_;
};
TORCH_MODULE(SparseToDenseNet);

// Shared by training and inference: rgb CV_8UC3 in RGB order and sparse
// CV_32F metres, both already at input size -> 1 x C x H x W tensor.
// Either Mat may be empty when the modality does not use it. prefilled_m:
// PrefillDepth's result when the caller already has it (training computes it
// on its loader threads); empty: computed here.
torch::Tensor MakeInputTensor(const ModelSpec& spec, const cv::Mat& rgb,
                              const cv::Mat& sparse_m, const cv::Mat& prefilled_m = cv::Mat());
// What the depth channel holds before scaling: spec.depth_prefill's fill of
// sparse_m (CV_32F metres), or sparse_m itself for "none"; for
// "bilateral+delaunay" CV_32FC2 (bilateral, Delaunay); for
// "bilateral+delaunay+minmax" CV_32FC4 (bilateral, Delaunay, window min, max).
cv::Mat PrefillDepth(const ModelSpec& spec, const cv::Mat& rgb, const cv::Mat& sparse_m);
// spec.sample_distance's channel: each pixel's Euclidean distance to the
// nearest sample (> 0 in sparse_m) over the mean spacing sqrt(pixels /
// samples), capped at ModelSpec::kSampleDistanceCap (everywhere without samples).
cv::Mat SampleDistance(const cv::Mat& sparse_m);

// Resize (height -> spec.resize_height, aspect kept, nearest for depth) +
// centre crop to input size. crop is the rectangle in resized coordinates;
// scale = resized / original.
struct NetworkInput {
  cv::Mat rgb;
  cv::Mat sparse_m;
  cv::Rect crop;
  double scale = 1.0;
};
// sparse_m is treated as samples: each one moves to the resized pixel that
// contains it (none lost or duplicated; the closer one wins a collision).
// When the resized width would not cover the crop, the frame is enlarged
// until it does. Either Mat may be empty.
NetworkInput PrepareFrame(const ModelSpec& spec, const cv::Mat& rgb,
                          const cv::Mat& sparse_m);
// The size PrepareFrame resizes a frame of `frame` size to (before the crop).
cv::Size ResizedFrameSize(const ModelSpec& spec, cv::Size frame);
// Moves each sample (> 0) of sparse_m to its pixel in an image of `size`.
cv::Mat ResizeSparseDepth(const cv::Mat& sparse_m, cv::Size size);

// Model file I/O (format: model_file.h). Save is atomic; fp16_storage
// halves the file, load converts back to f32.
void SaveModelFile(const std::string& path, SparseToDenseNet& net,
                   bool fp16_storage, const std::string& notes = "");
// Spec read from the file; throws s2d::Error naming path + what differs.
SparseToDenseNet LoadModelFile(const std::string& path);
// Fine-tuning: overwrites net's weights with a model file's. The file's
// architecture (ArchitectureSummary) and depth_scale must be net's; input size
// and normalisation may differ (the weights do not depend on them), and a file
// without model.sample_distance may start a net with it (first_layer conv):
// that channel's weights start at zero, so the net starts as the file's net.
void LoadWeightsFromModelFile(const std::string& path, SparseToDenseNet& net);

}  // namespace s2d::net
