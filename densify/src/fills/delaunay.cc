#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "fills.h"

namespace s2d::internal {
namespace {

// Rasterises one triangle: pixel centres inside it or on its edges get the
// barycentric blend of the vertices' inverse depths. Pixel centres on or inside
// the convex hull are exactly the trusted region (TrustedRegion), so every
// trusted pixel is interpolated, none extrapolated.
void RasteriseTriangle(const cv::Point2f v[3], const float inverse_depth[3], cv::Mat& inverse,
                       cv::Mat& covered) {
  constexpr double kEps = 1e-9;
  const double x0 = v[0].x, y0 = v[0].y, x1 = v[1].x, y1 = v[1].y, x2 = v[2].x, y2 = v[2].y;
  const double area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);  // twice the area, signed
  if (std::abs(area) < 1e-12) return;  // degenerate (collinear) triangle
  const int c_min = std::max(0, static_cast<int>(std::floor(std::min({x0, x1, x2}))));
  const int c_max = std::min(inverse.cols - 1, static_cast<int>(std::ceil(std::max({x0, x1, x2}))));
  const int r_min = std::max(0, static_cast<int>(std::floor(std::min({y0, y1, y2}))));
  const int r_max = std::min(inverse.rows - 1, static_cast<int>(std::ceil(std::max({y0, y1, y2}))));
  for (int r = r_min; r <= r_max; ++r) {
    float* out = inverse.ptr<float>(r);
    uint8_t* cov = covered.ptr<uint8_t>(r);
    for (int c = c_min; c <= c_max; ++c) {
      const double w1 = ((c - x0) * (y2 - y0) - (x2 - x0) * (r - y0)) / area;
      const double w2 = ((x1 - x0) * (r - y0) - (c - x0) * (y1 - y0)) / area;
      const double w0 = 1 - w1 - w2;
      if (w0 < -kEps || w1 < -kEps || w2 < -kEps) continue;
      out[c] = static_cast<float>(w0 * inverse_depth[0] + w1 * inverse_depth[1] +
                                  w2 * inverse_depth[2]);
      cov[c] = 255;
    }
  }
}

}  // namespace

cv::Mat FillDelaunay(const cv::Mat& sparse, const cv::Mat& nearest) {
  // Outside the hull (and for degenerate sample sets) the nearest fill stands.
  cv::Mat dense = nearest.empty() ? FillNearest(sparse) : nearest.clone();
  std::vector<cv::Point2f> points;
  for (int r = 0; r < sparse.rows; ++r) {
    const float* s = sparse.ptr<float>(r);
    for (int c = 0; c < sparse.cols; ++c)
      if (s[c] > 0) points.emplace_back(static_cast<float>(c), static_cast<float>(r));
  }
  if (points.size() < 3) return dense;
  const cv::Rect rect(0, 0, sparse.cols, sparse.rows);
  // Subdiv2D closes the triangulation with three virtual vertices a few image
  // sizes away; near-collinear hull points then form triangles with them instead
  // of with each other, leaving gaps along the hull. A far larger bounding box
  // pushes those vertices out so the real triangles cover the convex hull.
  const int margin = 50 * std::max(sparse.cols, sparse.rows);
  cv::Subdiv2D subdiv(cv::Rect(-margin, -margin, sparse.cols + 2 * margin, sparse.rows + 2 * margin));
  subdiv.insert(points);
  std::vector<cv::Vec6f> triangles;
  subdiv.getTriangleList(triangles);

  cv::Mat inverse(sparse.size(), CV_32F, cv::Scalar(0));
  cv::Mat covered = cv::Mat::zeros(sparse.size(), CV_8U);
  for (const cv::Vec6f& t : triangles) {
    cv::Point2f v[3];
    float inverse_depth[3];
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      v[k] = cv::Point2f(t[2 * k], t[2 * k + 1]);
      // Subdiv2D adds virtual vertices far outside the image: skip their triangles.
      const int c = static_cast<int>(std::lround(v[k].x));
      const int r = static_cast<int>(std::lround(v[k].y));
      inside = rect.contains(cv::Point(c, r)) && sparse.at<float>(r, c) > 0;
      if (inside) inverse_depth[k] = 1.f / sparse.at<float>(r, c);
    }
    if (inside) RasteriseTriangle(v, inverse_depth, inverse, covered);
  }
  for (int r = 0; r < sparse.rows; ++r) {
    const float* inv = inverse.ptr<float>(r);
    const uint8_t* cov = covered.ptr<uint8_t>(r);
    float* d = dense.ptr<float>(r);
    for (int c = 0; c < sparse.cols; ++c)
      if (cov[c] && inv[c] > 0) d[c] = 1.f / inv[c];
  }
  return dense;
}

}  // namespace s2d::internal
