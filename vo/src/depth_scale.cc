#include "s2d/vo/depth_scale.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "s2d/core/error.h"
#include "s2d/core/timing.h"

namespace s2d {
namespace {

// Median depth of the 5x5 neighbourhood of px when it is one surface, else 0.
double SurfaceDepthAt(const cv::Mat& depth, const Eigen::Vector2d& px) {
  const int cx = static_cast<int>(std::lround(px.x())), cy = static_cast<int>(std::lround(px.y()));
  std::vector<double> d;
  for (int y = cy - 2; y <= cy + 2; ++y) {
    for (int x = cx - 2; x <= cx + 2; ++x) {
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      const float v = depth.at<float>(y, x);
      if (std::isfinite(v) && v > 0) d.push_back(v);
    }
  }
  if (d.size() < 13) return 0;  // more than half the neighbourhood
  const auto [lo, hi] = std::minmax_element(d.begin(), d.end());
  const double median = Median(d);
  return *hi - *lo <= 0.05 * median ? median : 0;
}

}  // namespace

MapDepthScale MeasureMapDepthScale(const std::vector<Keyframe>& keyframes,
                                   const std::function<cv::Mat(int frame_index)>& measured_depth,
                                   int window, int min_samples) {
  Require(window >= 1, "MeasureMapDepthScale: window = " + std::to_string(window) + ": must be >= 1");
  MapDepthScale out;
  out.window = window;
  std::map<int, std::vector<double>> per_window;
  for (const Keyframe& kf : keyframes) {
    const cv::Mat depth = measured_depth(kf.frame_index);
    if (depth.empty()) continue;
    Require(depth.type() == CV_32F, "MeasureMapDepthScale: depth of frame " +
                                        std::to_string(kf.frame_index) + " is not CV_32F metres");
    const Eigen::Isometry3d cam_from_world = kf.world_from_cam.inverse();
    std::vector<double> ratios;
    for (const LandmarkObservation& o : kf.landmarks) {
      const double z = (cam_from_world * o.point_in_world).z();
      const double measured = SurfaceDepthAt(depth, o.pixel);
      if (z > 0 && measured > 0) ratios.push_back(measured / z);
    }
    if (static_cast<int>(ratios.size()) < min_samples) continue;
    out.keyframes.push_back({kf.frame_index, static_cast<int>(ratios.size()), Median(ratios)});
    per_window[kf.frame_index / window].push_back(out.keyframes.back().ratio);
  }
  for (auto& [w, r] : per_window) out.window_ratios.push_back(Median(r));
  if (out.window_ratios.size() >= 2) {
    std::vector<double> s = out.window_ratios;
    std::sort(s.begin(), s.end());
    out.spread = (s.back() - s.front()) / Median(s);
  }
  return out;
}

}  // namespace s2d
