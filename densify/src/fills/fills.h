#pragma once
// Internal: classical fills (no model). Each takes CV_32F sparse metres (0 = no
// sample) and returns CV_32F dense metres of the same size: every pixel gets a
// value (outside the samples' convex hull they extrapolate, mostly as nearest
// neighbour) so the output is dense; the trusted mask says what to trust. No
// samples at all -> all zero. Inputs are validated by the caller.
#include <memory>

#include <opencv2/core.hpp>

#include "s2d/densify/depth_predictor.h"

namespace s2d::internal {

// Each pixel takes the depth of its nearest sample (L2, OpenCV's 5x5 distance
// transform, so "nearest" is within a fraction of a pixel of exact).
cv::Mat FillNearest(const cv::Mat& sparse);

// Piecewise-linear interpolation of INVERSE depth on the Delaunay triangulation
// of the samples (exact for a plane under perspective, since 1/z is affine in the
// pixel coordinates of a plane); nearest neighbour outside the hull.
// nearest: FillNearest(sparse), when the caller has it already (else computed).
cv::Mat FillDelaunay(const cv::Mat& sparse, const cv::Mat& nearest = cv::Mat());

// The nearest (smallest) and farthest (largest) sample depth in a square
// window of half-size round(MeanSampleSpacing) around each pixel: at a depth
// edge one of them is the foreground's depth and the other the background's,
// where the two fills above blur or carry one across the edge. Pixels with no
// sample in their window take `fallback` (same size, CV_32F).
void FillWindowMinMax(const cv::Mat& sparse, const cv::Mat& fallback, cv::Mat& window_min,
                      cv::Mat& window_max);

// IP-Basic (Ku et al. 2018) morphological fill with kernel sizes scaled to the
// mean sample spacing (see ipbasic.cc).
cv::Mat FillIpBasic(const cv::Mat& sparse);

// Joint bilateral interpolation guided by rgb (CV_8UC3): Gaussian weights in
// space (sigma = mean sample spacing) times Gaussian weights on the colour
// difference between the pixel and the sample; nearest neighbour where no
// sample is in reach (nearest: as for FillDelaunay).
cv::Mat FillBilateral(const cv::Mat& rgb, const cv::Mat& sparse,
                      const cv::Mat& nearest = cv::Mat());

// Mean spacing between samples if they were spread evenly: sqrt(area / n), px.
double MeanSampleSpacing(const cv::Mat& sparse);

std::unique_ptr<DepthPredictor> CreateClassicalFill(const DepthPredictorOptions& options);

}  // namespace s2d::internal
