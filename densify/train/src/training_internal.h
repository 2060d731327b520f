#pragma once
// Internal pieces of training.cc that tests and evaluation.cc use. Only the
// loss needs torch; CropPredictor keeps torch out of its users.
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "s2d/densify/model_spec.h"

namespace s2d::train {

// A loaded model predicting on network-size crops (no resize inside): rgb
// CV_8UC3 and sparse CV_32F metres of spec().input size -> CV_32F metres of
// the same size (bilinear from the output size if it differs).
class CropPredictor {
 public:
  virtual ~CropPredictor() = default;
  static std::unique_ptr<CropPredictor> Load(const std::string& model_path, int num_threads);
  virtual const ModelSpec& spec() const = 0;
  virtual cv::Mat Predict(const cv::Mat& rgb, const cv::Mat& sparse_m) = 0;
};

}  // namespace s2d::train

#ifdef S2D_TRAINING_WITH_TORCH
#include <torch/torch.h>
namespace s2d::train {
// Mean loss over pixels with target > 0: "l1", "l2" or "berhu" (c = 0.2 max
// |error| over the batch's valid pixels, treated as a constant); "rmse" is the
// mean over images of each image's RMSE on its valid pixels. pred and target:
// same shape (N, 1, H, W), target in network units. "rmse_vs_fill" weighs
// each image's RMSE by 1 / fill_rmse[i] (N values, the RMSE of that image's
// better classical fill; BetterFillRmse), the weights normalised to mean 1 over
// the images that have valid pixels.
torch::Tensor MaskedLoss(const std::string& kind, const torch::Tensor& pred,
                         const torch::Tensor& target, const torch::Tensor& fill_rmse = {});
}  // namespace s2d::train
#endif
