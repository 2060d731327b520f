// The classical fills behind the DepthPredictor interface.
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <utility>

#include "fills.h"
#include "s2d/core/error.h"

namespace s2d::internal {
namespace {

class ClassicalFill : public DepthPredictor {
 public:
  using Fill = std::function<cv::Mat(const cv::Mat& rgb, const cv::Mat& sparse)>;
  ClassicalFill(const DepthPredictorOptions& options, bool needs_rgb, Fill fill)
      : needs_rgb_(needs_rgb), fill_(std::move(fill)) {
    options_ = options;
  }
  std::string Name() const override { return options_.backend; }
  bool NeedsRgb() const override { return needs_rgb_; }
  cv::Mat PredictDepth(const cv::Mat& rgb, const cv::Mat& sparse) override {
    CheckPredictorInputs(rgb, sparse, needs_rgb_, Name());
    // Non-finite or negative samples are no samples; copy only when there are any
    // (a large allocation per frame is measurable).
    bool is_clean = true;
    for (int r = 0; r < sparse.rows && is_clean; ++r) {
      const float* p = sparse.ptr<float>(r);
      for (int c = 0; c < sparse.cols; ++c)
        if (!(p[c] >= 0 && p[c] < std::numeric_limits<float>::infinity())) {
          is_clean = false;
          break;
        }
    }
    if (is_clean) return fill_(rgb, sparse);
    cv::Mat clean = sparse.clone();
    for (int r = 0; r < clean.rows; ++r) {
      float* p = clean.ptr<float>(r);
      for (int c = 0; c < clean.cols; ++c)
        if (!(p[c] > 0 && std::isfinite(p[c]))) p[c] = 0;
    }
    return fill_(rgb, clean);
  }

 private:
  bool needs_rgb_;
  Fill fill_;
};

}  // namespace

std::unique_ptr<DepthPredictor> CreateClassicalFill(const DepthPredictorOptions& options) {
  const std::string& b = options.backend;
  if (b == "nearest")
    return std::make_unique<ClassicalFill>(
        options, false, [](const cv::Mat&, const cv::Mat& s) { return FillNearest(s); });
  if (b == "delaunay")
    return std::make_unique<ClassicalFill>(
        options, false, [](const cv::Mat&, const cv::Mat& s) { return FillDelaunay(s); });
  if (b == "ipbasic")
    return std::make_unique<ClassicalFill>(
        options, false, [](const cv::Mat&, const cv::Mat& s) { return FillIpBasic(s); });
  if (b == "bilateral")
    return std::make_unique<ClassicalFill>(
        options, true, [](const cv::Mat& rgb, const cv::Mat& s) { return FillBilateral(rgb, s); });
  return nullptr;
}

}  // namespace s2d::internal
