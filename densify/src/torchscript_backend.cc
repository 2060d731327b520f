// The `torchscript` backend: a user's own network, traced or scripted in
// PyTorch (torch.jit.trace / torch.jit.script, then .save()).
//
// Contract of the module's forward, at the input image's resolution H x W:
//   forward(rgb, sparse)  rgb    1 x 3 x H x W float32, RGB order, values in
//                                [0, 1] (no mean/std: normalise inside the
//                                module if the network needs it)
//                         sparse 1 x 1 x H x W float32 metres, 0 = none
//   or forward(x)         x = cat(rgb, sparse) along dim 1: 1 x 4 x H x W
//   returns               depth in metres, 1 x 1 x h x w, 1 x h x w or h x w
//                         (a tuple/list: its first element); another h x w is
//                         resized bilinearly to H x W.
// Frames are passed at their own size: a network that needs multiples of 32
// (or a fixed size) must pad/resize inside the module.
#include <torch/script.h>
#include <torch/torch.h>

#include "backends.h"
#include "s2d/core/error.h"

namespace s2d::internal {
namespace {

class TorchScriptPredictor : public DepthPredictor {
 public:
  explicit TorchScriptPredictor(const DepthPredictorOptions& options) {
    options_ = options;
    const std::string& path = options.model_path;
    Require(!path.empty(), "torchscript backend: no model file given (densify.model_path / --model)");
    torch::set_num_threads(options.num_threads);
    try {
      module_ = torch::jit::load(path);
    } catch (const c10::Error& e) {
      const std::string what = e.what();
      ThrowFileError(path, "cannot load as a TorchScript module (" +
                               what.substr(0, what.find('\n')) + ")");
    }
    module_.eval();
    if (!module_.find_method("forward")) ThrowFileError(path, "TorchScript module has no forward()");
    const size_t args = module_.get_method("forward").function().getSchema().arguments().size();
    num_inputs_ = int(args) - 1;  // minus self
    if (num_inputs_ != 1 && num_inputs_ != 2) {
      ThrowFileError(path, "forward() takes " + std::to_string(num_inputs_) +
                               " inputs; the torchscript backend passes (rgb, sparse) or one "
                               "4-channel tensor");
    }
  }

  std::string Name() const override { return "torchscript"; }
  bool NeedsRgb() const override { return true; }

  cv::Mat PredictDepth(const cv::Mat& rgb, const cv::Mat& sparse) override {
    Require(!sparse.empty() && sparse.type() == CV_32F,
            "torchscript: sparse depth must be CV_32FC1 metres");
    Require(!rgb.empty() && rgb.type() == CV_8UC3 && rgb.size() == sparse.size(),
            "torchscript: needs a CV_8UC3 RGB image of the sparse depth's size");
    const int64_t h = sparse.rows, w = sparse.cols;
    torch::InferenceMode inference;
    cv::Mat rgb_contiguous = rgb.isContinuous() ? rgb : rgb.clone();
    cv::Mat sparse_contiguous = sparse.isContinuous() ? sparse : sparse.clone();
    torch::Tensor rgb_t = torch::from_blob(rgb_contiguous.data, {1, h, w, 3}, torch::kUInt8)
                              .permute({0, 3, 1, 2})
                              .to(torch::kFloat32)
                              .div(255.0)
                              .contiguous();
    torch::Tensor sparse_t =
        torch::from_blob(sparse_contiguous.data, {1, 1, h, w}, torch::kFloat32).clone();
    std::vector<torch::jit::IValue> inputs;
    if (num_inputs_ == 2) {
      inputs = {rgb_t, sparse_t};
    } else {
      inputs = {torch::cat({rgb_t, sparse_t}, 1)};
    }
    torch::jit::IValue out;
    try {
      out = module_.forward(inputs);
    } catch (const std::exception& e) {
      const std::string what = e.what();
      ThrowFileError(options_.model_path,
                     "forward() failed on a " + std::to_string(w) + "x" + std::to_string(h) +
                         " frame: " + what.substr(0, what.find('\n')));
    }
    if (out.isTuple()) out = out.toTuple()->elements().at(0);
    if (out.isList()) out = out.toList().get(0);
    if (!out.isTensor()) ThrowFileError(options_.model_path, "forward() did not return a tensor");
    torch::Tensor y = out.toTensor().to(torch::kCPU, torch::kFloat32);
    while (y.dim() > 2 && y.size(0) == 1) y = y.squeeze(0);
    if (y.dim() != 2) {
      ThrowFileError(options_.model_path, "forward() returned shape " +
                                              c10::str(y.sizes()) + ", expected 1 x 1 x h x w");
    }
    if (y.size(0) != h || y.size(1) != w) {
      y = torch::nn::functional::interpolate(
              y.view({1, 1, y.size(0), y.size(1)}),
              torch::nn::functional::InterpolateFuncOptions()
                  .size(std::vector<int64_t>{h, w})
                  .mode(torch::kBilinear)
                  .align_corners(false))
              .view({h, w});
    }
    y = y.contiguous();
    return cv::Mat(int(h), int(w), CV_32F, y.data_ptr<float>()).clone();
  }

 private:
  torch::jit::Module module_;
  int num_inputs_ = 2;
};

}  // namespace

std::unique_ptr<DepthPredictor> CreateTorchScriptPredictor(const DepthPredictorOptions& options) {
  return std::make_unique<TorchScriptPredictor>(options);
}

}  // namespace s2d::internal
