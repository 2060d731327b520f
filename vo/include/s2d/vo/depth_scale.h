// How well a monocular map keeps its metric scale, judged against measured
// depth (an RGB-D sequence's depth images, which the VO does not see beyond
// the first frame). A trajectory-based scale (Sim(3) per window of frames)
// mixes scale with every other pose error and is ill-conditioned on windows
// where the camera mostly rotates; the depth of the map's own points is not.
#pragma once

#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "s2d/vo/visual_odometry.h"

namespace s2d {

struct KeyframeDepthScale {
  int frame_index = -1;
  int samples = 0;   // observations with a usable measured depth
  double ratio = 0;  // median of measured depth / map depth over them
};

struct MapDepthScale {
  std::vector<KeyframeDepthScale> keyframes;  // those with at least min_samples
  int window = 100;                           // frames per window
  std::vector<double> window_ratios;          // median keyframe ratio per window
  double spread = 0;  // (max - min) / median of window_ratios; 0 with fewer than 2
};

// measured_depth(frame_index): CV_32F metres (0 = none) at the keyframe's raw
// pixels, or empty when that frame has none. A pixel's depth is the median of
// its 5x5 neighbourhood, used only where the neighbourhood is one surface
// (spread within 5 %): keypoints sit on corners, often on depth edges.
MapDepthScale MeasureMapDepthScale(const std::vector<Keyframe>& keyframes,
                                   const std::function<cv::Mat(int frame_index)>& measured_depth,
                                   int window = 100, int min_samples = 20);

}  // namespace s2d
