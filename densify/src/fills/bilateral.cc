// Joint bilateral interpolation of sparse depth guided by the colour image:
//   d(p) = sum_q w(p, q) d(q) / sum_q w(p, q) over the samples q near p,
//   w = exp(-|p - q|^2 / (2 sigma_s^2)) * exp(-|I(p) - I(q)|^2 / (2 sigma_c^2)),
// with sigma_s = the mean sample spacing (so a pixel sees ~20 samples whatever
// the density) and sigma_c on RGB in 0..255. Samples are bucketed in a grid of
// cell size = the search radius, so each pixel visits only 3x3 cells.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core/hal/hal.hpp>
#include <opencv2/core/utility.hpp>

#include "fills.h"

namespace s2d::internal {
namespace {

constexpr double kSigmaColour = 20.0;  // RGB distance (0..255) at which weight falls to e^-1/2
constexpr double kRadiusSigmas = 2.5;  // search radius in sigma_s
constexpr float kMinWeight = 1e-12f;   // below: no usable sample, use nearest

struct Sample {
  float x, y, depth;
  float r, g, b;
};

}  // namespace

cv::Mat FillBilateral(const cv::Mat& rgb, const cv::Mat& sparse, const cv::Mat& nearest) {
  // Extrapolation where no sample is in reach.
  cv::Mat dense = nearest.empty() ? FillNearest(sparse) : nearest.clone();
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
  // Per row and grid column, the exponents of every (sample, pixel of the
  // column span within its radius) pair are written into one block and
  // exponentiated at once (OpenCV's vectorised exp); the loops over pixels
  // have no branches or reductions, so the compiler vectorises them too.
  cv::parallel_for_(cv::Range(0, sparse.rows), [&](const cv::Range& rows) {
    std::vector<float> pr(cell), pg(cell), pb(cell), sum_w(cell), sum_wd(cell);
    std::vector<float> exponent, weight;
    std::vector<int> reach;         // samples within radius of the row, 3x3 cells around
    std::vector<int> first, count;  // per sample in reach: its pixels of the span
    for (int r = rows.start; r < rows.end; ++r) {
      const cv::Vec3b* im = rgb.ptr<cv::Vec3b>(r);
      float* out = dense.ptr<float>(r);
      const int gr = r / cell;
      for (int gc = 0; gc < grid_cols; ++gc) {
        const int c0 = gc * cell, span = std::min(cell, sparse.cols - c0);
        reach.clear();
        for (int yy = std::max(0, gr - 1); yy <= std::min(grid_rows - 1, gr + 1); ++yy) {
          for (int xx = std::max(0, gc - 1); xx <= std::min(grid_cols - 1, gc + 1); ++xx) {
            for (int i : grid[yy * grid_cols + xx]) {
              const float dy = samples[i].y - r;
              if (dy * dy <= radius2) reach.push_back(i);
            }
          }
        }
        if (reach.empty()) continue;
        for (int k = 0; k < span; ++k) {
          pr[k] = im[c0 + k][0];
          pg[k] = im[c0 + k][1];
          pb[k] = im[c0 + k][2];
        }
        // Per sample, the pixels of the span within the radius are one interval.
        first.resize(reach.size());
        count.resize(reach.size());
        size_t total = 0;
        for (size_t j = 0; j < reach.size(); ++j) {
          const Sample& q = samples[reach[j]];
          const float dy = q.y - r;
          const float half = std::sqrt(std::max(0.f, radius2 - dy * dy));
          const int lo = std::max(0, static_cast<int>(std::ceil(q.x - half)) - c0);
          const int hi = std::min(span - 1, static_cast<int>(std::floor(q.x + half)) - c0);
          first[j] = lo;
          count[j] = std::max(0, hi - lo + 1);
          total += count[j];
        }
        exponent.resize(total);
        weight.resize(total);
        const float* __restrict red = pr.data();
        const float* __restrict green = pg.data();
        const float* __restrict blue = pb.data();
        size_t offset = 0;
        for (size_t j = 0; j < reach.size(); ++j) {
          const Sample& q = samples[reach[j]];
          const float dy = q.y - r, dy2 = dy * dy;
          const float x0 = q.x - static_cast<float>(c0);
          float* __restrict e = exponent.data() + offset;
          for (int k = first[j], n = 0; n < count[j]; ++k, ++n) {
            const float dx = x0 - static_cast<float>(k);
            const float cr = q.r - red[k], cg = q.g - green[k], cb = q.b - blue[k];
            e[n] = -(dx * dx + dy2) * inv_2ss - (cr * cr + cg * cg + cb * cb) * inv_2sc;
          }
          offset += count[j];
        }
        cv::hal::exp32f(exponent.data(), weight.data(), static_cast<int>(total));
        std::fill(sum_w.begin(), sum_w.end(), 0.f);
        std::fill(sum_wd.begin(), sum_wd.end(), 0.f);
        offset = 0;
        for (size_t j = 0; j < reach.size(); ++j) {
          const float depth = samples[reach[j]].depth;
          const float* __restrict w = weight.data() + offset;
          float* __restrict acc_w = sum_w.data() + first[j];
          float* __restrict acc_wd = sum_wd.data() + first[j];
          for (int n = 0; n < count[j]; ++n) {
            acc_w[n] += w[n];
            acc_wd[n] += w[n] * depth;
          }
          offset += count[j];
        }
        for (int k = 0; k < span; ++k)
          if (sum_w[k] > kMinWeight) out[c0 + k] = sum_wd[k] / sum_w[k];
      }
    }
  });
  // Samples keep their measured depth.
  sparse.copyTo(dense, sparse > 0);
  return dense;
}

}  // namespace s2d::internal
