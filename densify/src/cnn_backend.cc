// The `cnn` backend: our Sparse-to-Dense network from a model file.
//
// Preprocessing: the frame is resized exactly as for training (height ->
// spec.resize_height, aspect kept; RGB bilinear, sparse samples moved to their
// resized pixel, none lost), but the network then runs on the WHOLE resized
// frame instead of the training centre crop: it is fully convolutional, so
// every input pixel gets a prediction and nothing outside a crop has to be
// invented. The prediction is upsampled by the head to the resized size
// (scaled by output/input size of the spec) and resized bilinearly back to
// the input resolution.
#include <torch/torch.h>

#include <opencv2/imgproc.hpp>

#include "backends.h"
#include "network.h"
#include "s2d/core/error.h"

namespace s2d::internal {
namespace {

std::string SizeText(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

class CnnPredictor : public DepthPredictor {
 public:
  explicit CnnPredictor(const DepthPredictorOptions& options) : net_(nullptr) {
    options_ = options;
    Require(!options.model_path.empty(),
            "cnn backend: no model file given (densify.model_path / --model)");
    torch::set_num_threads(options.num_threads);
    net_ = net::LoadModelFile(options.model_path);
    net_->PrepareForInference(/*fold_batchnorm=*/true, /*fast_upproj=*/true);
  }

  std::string Name() const override { return "cnn"; }
  bool NeedsRgb() const override { return net_->spec().UsesRgb(); }

  cv::Mat PredictDepth(const cv::Mat& rgb, const cv::Mat& sparse) override {
    const ModelSpec& spec = net_->spec();
    Require(!sparse.empty() && sparse.type() == CV_32F,
            "cnn: sparse depth must be CV_32FC1 metres");
    if (spec.UsesRgb()) {
      Require(!rgb.empty() && rgb.type() == CV_8UC3,
              "cnn: model " + options_.model_path + " (modality " + spec.modality +
                  ") needs an RGB image of type CV_8UC3");
      Require(rgb.size() == sparse.size(),
              "cnn: rgb is " + SizeText(rgb) + " but sparse depth is " + SizeText(sparse));
    }
    const cv::Size resized = net::ResizedFrameSize(spec, sparse.size());
    cv::Mat rgb_resized, sparse_resized;
    if (spec.UsesRgb()) cv::resize(rgb, rgb_resized, resized, 0, 0, cv::INTER_LINEAR);
    if (spec.UsesDepth()) sparse_resized = net::ResizeSparseDepth(sparse, resized);
    const int64_t out_h = std::max<int64_t>(
        1, std::lround(double(resized.height) * spec.output_height / spec.input_height));
    const int64_t out_w = std::max<int64_t>(
        1, std::lround(double(resized.width) * spec.output_width / spec.input_width));

    torch::InferenceMode inference;
    torch::Tensor x = net::MakeInputTensor(spec, rgb_resized, sparse_resized);
    torch::Tensor y = net_->Forward(x, out_h, out_w).contiguous();
    cv::Mat depth;  // owns its pixels (the tensor's memory goes away with y)
    cv::Mat(int(out_h), int(out_w), CV_32F, y.data_ptr<float>())
        .convertTo(depth, CV_32F, 1.0 / spec.depth_scale);
    if (depth.size() != sparse.size()) {
      cv::Mat full;
      cv::resize(depth, full, sparse.size(), 0, 0, cv::INTER_LINEAR);
      depth = full;
    }
    return depth;
  }

 private:
  net::SparseToDenseNet net_;
};

}  // namespace

std::unique_ptr<DepthPredictor> CreateCnnPredictor(const DepthPredictorOptions& options) {
  return std::make_unique<CnnPredictor>(options);
}

}  // namespace s2d::internal
