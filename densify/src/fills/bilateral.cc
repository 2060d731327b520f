// Joint bilateral interpolation of sparse depth guided by the colour image:
//   d(p) = sum_q w(p, q) d(q) / sum_q w(p, q) over the samples q near p,
//   w = exp(-|p - q|^2 / (2 sigma_s^2)) * exp(-|I(p) - I(q)|^2 / (2 sigma_c^2)),
// with sigma_s = the mean sample spacing (so a pixel sees ~20 samples whatever
// the density) and sigma_c on RGB in 0..255. Samples are bucketed in a grid of
// cell size = the search radius, so each pixel visits only 3x3 cells.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "fills.h"

namespace s2d::internal {
namespace {

constexpr double kSigmaColour = 20.0;  // RGB distance (0..255) at which weight falls to e^-1/2
constexpr double kRadiusSigmas = 2.5;  // search radius in sigma_s
constexpr double kMinWeight = 1e-12;   // below: no usable sample, use nearest

struct Sample {
  float x, y, depth;
  float r, g, b;
};

}  // namespace

cv::Mat FillBilateral(const cv::Mat& rgb, const cv::Mat& sparse) {
  cv::Mat dense = FillNearest(sparse);  // extrapolation where no sample is in reach
  std::vector<Sample> samples;
  for (int r = 0; r < sparse.rows; ++r) {
    const float* s = sparse.ptr<float>(r);
    const cv::Vec3b* im = rgb.ptr<cv::Vec3b>(r);
    for (int c = 0; c < sparse.cols; ++c)
      if (s[c] > 0)
        samples.push_back({static_cast<float>(c), static_cast<float>(r), s[c],
                           static_cast<float>(im[c][0]), static_cast<float>(im[c][1]),
                           static_cast<float>(im[c][2])});
  }
  if (samples.empty()) return dense;

  const double sigma_s = std::max(1.0, MeanSampleSpacing(sparse));
  const double radius = kRadiusSigmas * sigma_s;
  const int cell = std::max(1, static_cast<int>(std::ceil(radius)));
  const int grid_cols = (sparse.cols + cell - 1) / cell,
            grid_rows = (sparse.rows + cell - 1) / cell;
  std::vector<std::vector<int>> grid(static_cast<size_t>(grid_cols) * grid_rows);
  for (size_t i = 0; i < samples.size(); ++i)
    grid[static_cast<int>(samples[i].y) / cell * grid_cols + static_cast<int>(samples[i].x) / cell]
        .push_back(static_cast<int>(i));

  const float inv_2ss = static_cast<float>(1.0 / (2 * sigma_s * sigma_s));
  const float inv_2sc = static_cast<float>(1.0 / (2 * kSigmaColour * kSigmaColour));
  const float radius2 = static_cast<float>(radius * radius);
  // Rows are independent: OpenCV's worker threads share them (cv::setNumThreads).
  cv::parallel_for_(cv::Range(0, sparse.rows), [&](const cv::Range& rows) {
    for (int r = rows.start; r < rows.end; ++r) {
      const cv::Vec3b* im = rgb.ptr<cv::Vec3b>(r);
      float* out = dense.ptr<float>(r);
      const int gr = r / cell;
      for (int c = 0; c < sparse.cols; ++c) {
        const int gc = c / cell;
        const float pr = im[c][0], pg = im[c][1], pb = im[c][2];
        double sum_w = 0, sum_wd = 0;
        for (int yy = std::max(0, gr - 1); yy <= std::min(grid_rows - 1, gr + 1); ++yy) {
          for (int xx = std::max(0, gc - 1); xx <= std::min(grid_cols - 1, gc + 1); ++xx) {
            for (int i : grid[yy * grid_cols + xx]) {
              const Sample& q = samples[i];
              const float dx = q.x - c, dy = q.y - r;
              const float d2 = dx * dx + dy * dy;
              if (d2 > radius2) continue;
              const float cr = q.r - pr, cg = q.g - pg, cb = q.b - pb;
              const float w = std::exp(-d2 * inv_2ss - (cr * cr + cg * cg + cb * cb) * inv_2sc);
              sum_w += w;
              sum_wd += w * q.depth;
            }
          }
        }
        if (sum_w > kMinWeight) out[c] = static_cast<float>(sum_wd / sum_w);
      }
    }
  });
  // Samples keep their measured depth.
  sparse.copyTo(dense, sparse > 0);
  return dense;
}

}  // namespace s2d::internal
