// IP-Basic (Ku, Harakeh, Waslander, "In Defense of Classical Image Processing:
// Fast Depth Completion on the CPU", CRV 2018), adapted to very sparse input.
//
// The original works on projected 64-beam LiDAR (a sample every ~4-5 px) with
// fixed kernels: 5x5 diamond dilation, 5x5 closing, 7x7 hole fill, extension
// to the top, 31x31 large hole fill, 5x5 median + 5x5 Gaussian blur. Here the
// input may be 200 samples in 228x304 (a sample every ~19 px), so kernels scale
// with the mean sample spacing s = sqrt(area / n) and never drop below the
// original sizes: diamond radius ~ s / 4, closing ~ s / 4, hole fill ~ s / 2,
// extension to the top, then the large fill as REPEATED ~ s / 2 fills (one big
// max-filter would hand every pixel the nearest surface in a wide window, a
// strong foreground bias at this density: measured 0.80 m vs 0.65 m RMSE on
// nyu_five), and a Gaussian blur ~ s to smooth the piecewise-constant result.
// Whatever is still empty after 50 rounds becomes nearest neighbour.
//
// Depth is inverted (D - d, D above the farthest sample) so that the max-filter
// of a dilation prefers the NEARER surface at occlusion boundaries, as the paper.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "fills.h"

namespace s2d::internal {
namespace {

int Odd(double size, int min_size) {
  int k = std::max(min_size, static_cast<int>(std::lround(size)));
  return k % 2 == 1 ? k : k + 1;
}

// Fills empty (0) pixels of `inverted` with the dilation by a full k x k kernel.
void FillEmpty(cv::Mat& inverted, int k) {
  cv::Mat dilated;
  cv::dilate(inverted, dilated, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  dilated.copyTo(inverted, inverted == 0);
}

}  // namespace

cv::Mat FillIpBasic(const cv::Mat& sparse) {
  double max_depth = 0;
  cv::minMaxLoc(sparse, nullptr, &max_depth);
  if (max_depth <= 0) return cv::Mat::zeros(sparse.size(), CV_32F);
  const double s = MeanSampleSpacing(sparse);
  const float offset = static_cast<float>(max_depth + 1.0);  // inverted samples are >= 1
  const cv::Mat has_sample = sparse > 0;
  cv::Mat inverted = cv::Mat::zeros(sparse.size(), CV_32F);
  cv::subtract(cv::Scalar(offset), sparse, inverted, has_sample);

  // 1. Diamond dilation: a 3x3 cross applied n times is a diamond of radius n,
  //    much cheaper than one large non-rectangular kernel.
  const int diamond_radius = std::max(2, static_cast<int>(std::lround(s / 4)));
  cv::dilate(inverted, inverted, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)),
             cv::Point(-1, -1), diamond_radius);
  // 2. Small hole closure.
  const int close_k = Odd(s / 4, 5);
  cv::morphologyEx(inverted, inverted, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(close_k, close_k)));
  // 3. Small hole fill.
  FillEmpty(inverted, Odd(s / 2, 7));
  // 4. Extension to the top: above each column's top-most value, repeat it.
  for (int c = 0; c < inverted.cols; ++c) {
    int top = 0;
    while (top < inverted.rows && inverted.at<float>(top, c) == 0) ++top;
    if (top == inverted.rows) continue;
    const float v = inverted.at<float>(top, c);
    for (int r = 0; r < top; ++r) inverted.at<float>(r, c) = v;
  }
  // 5. Large hole fill by repeated moderate fills, then nearest neighbour.
  const int fill_k = Odd(s / 2, 7);
  for (int i = 0; i < 50 && cv::countNonZero(inverted == 0) > 0; ++i) FillEmpty(inverted, fill_k);
  if (cv::countNonZero(inverted == 0) > 0) {
    const cv::Mat nearest = FillNearest(inverted);
    nearest.copyTo(inverted, inverted == 0);
  }
  // 6. Median (removes outliers) + Gaussian blur (smooths the diamonds).
  cv::medianBlur(inverted, inverted, 5);
  const int blur_k = Odd(s, 5);
  cv::GaussianBlur(inverted, inverted, cv::Size(blur_k, blur_k), 0, 0, cv::BORDER_REPLICATE);
  // 7. Re-invert.
  cv::Mat dense;
  cv::subtract(cv::Scalar(offset), inverted, dense);
  return dense;
}

}  // namespace s2d::internal
