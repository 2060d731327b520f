#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "fills.h"

namespace s2d::internal {

double MeanSampleSpacing(const cv::Mat& sparse) {
  const int n = cv::countNonZero(sparse > 0);
  if (n == 0) return std::hypot(sparse.cols, sparse.rows);
  return std::sqrt(static_cast<double>(sparse.total()) / n);
}

cv::Mat FillNearest(const cv::Mat& sparse) {
  cv::Mat dense = cv::Mat::zeros(sparse.size(), CV_32F);
  const cv::Mat has_sample = sparse > 0;
  if (cv::countNonZero(has_sample) == 0) return dense;
  // distanceTransform measures the distance to the nearest ZERO pixel and, with
  // DIST_LABEL_PIXEL, labels each zero pixel separately: samples are the zeros.
  cv::Mat distance, labels;
  cv::distanceTransform(~has_sample, distance, labels, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  // Label -> depth, read at the samples themselves (no assumption on label order).
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  std::vector<float> depth_of_label(static_cast<size_t>(max_label) + 1, 0.f);
  for (int r = 0; r < sparse.rows; ++r) {
    const float* s = sparse.ptr<float>(r);
    const int* l = labels.ptr<int>(r);
    for (int c = 0; c < sparse.cols; ++c)
      if (s[c] > 0) depth_of_label[l[c]] = s[c];
  }
  for (int r = 0; r < sparse.rows; ++r) {
    const int* l = labels.ptr<int>(r);
    float* d = dense.ptr<float>(r);
    for (int c = 0; c < sparse.cols; ++c) d[c] = depth_of_label[l[c]];
  }
  return dense;
}

void FillWindowMinMax(const cv::Mat& sparse, const cv::Mat& fallback, cv::Mat& window_min,
                      cv::Mat& window_max) {
  const int half = int(std::lround(MeanSampleSpacing(sparse)));
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, {2 * half + 1, 2 * half + 1});
  const cv::Mat no_sample = ~(sparse > 0);  // NaN and <= 0 are not samples
  // Non-samples are 0 for the max and +FLT_MAX for the min, so neither picks them.
  cv::Mat depth = sparse.clone();
  depth.setTo(0.f, no_sample);
  cv::dilate(depth, window_max, kernel);
  depth.setTo(std::numeric_limits<float>::max(), no_sample);
  cv::erode(depth, window_min, kernel);
  const cv::Mat uncovered = window_min == std::numeric_limits<float>::max();
  fallback.copyTo(window_max, uncovered);
  fallback.copyTo(window_min, uncovered);
}

}  // namespace s2d::internal
