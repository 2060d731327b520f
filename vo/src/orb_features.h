#pragma once
// Internal: ORB features with spatial bucketing, undistorted before any geometry,
// and Hamming matching (brute force with ratio test / cross-check, or by
// projection into a window through a grid over undistorted pixels).
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/core/hal/hal.hpp>
#include <opencv2/features2d.hpp>
#include <utility>
#include <vector>

#include "s2d/core/camera.h"
#include "s2d/vo/visual_odometry.h"

namespace s2d::vo {

struct Features {
  std::vector<cv::KeyPoint> keypoints;          // raw (distorted) pixels
  cv::Mat descriptors;                          // CV_8U, one 32-byte row per keypoint
  std::vector<Eigen::Vector2d> normalized;      // undistorted (x/z, y/z)
  std::vector<Eigen::Vector2d> undistorted_px;  // undistorted pixels
  std::vector<Eigen::Vector3d> bearings;        // unit rays
  std::vector<double> weight;                   // 1 / pixel sigma: 1 / scale^octave

  size_t size() const { return keypoints.size(); }
  // Keypoints whose undistorted pixel lies within `radius` of `px`.
  void InRadius(const Eigen::Vector2d& px, double radius, std::vector<int>* out) const;

  // Grid over undistorted pixels for InRadius.
  double grid_x0 = 0, grid_y0 = 0, cell = 16;
  int grid_cols = 0, grid_rows = 0;
  std::vector<std::vector<int>> grid;
};

// ORB as cv::ORB computes it (same pyramid, FAST corners per level, intensity-
// centroid angles, rotated BRIEF), with the pyramid built once per frame and
// angles and descriptors computed only for the keypoints bucketing keeps.
// Not thread-safe: Extract reuses the pyramid buffers.
class FeatureExtractor {
 public:
  FeatureExtractor(const PinholeCamera& camera, const VoConfig& config);
  Features Extract(const cv::Mat& gray);
  // Undistorted image bounds (min x, min y, max x, max y) in pixels.
  const Eigen::Vector4d& bounds() const { return bounds_; }

 private:
  // FAST corners of every level (cv::ORB's per-level quota and border), in
  // level-0 pixels, octave = level; angles not yet set.
  void DetectCorners(int fast_threshold, std::vector<cv::KeyPoint>* out) const;
  // Intensity-centroid orientation (degrees) of a corner at level pixel (x, y).
  float CentroidAngle(const cv::Mat& level, int x, int y) const;

  PinholeCamera camera_;
  VoConfig config_;
  cv::Ptr<cv::ORB> orb_level_;   // descriptors of one pyramid level (nlevels = 1)
  cv::Ptr<cv::ORB> orb_harris_;  // orb_harris_score: cv::ORB's own detector (Harris ranking)
  std::vector<float> level_scale_;
  std::vector<int> level_quota_;        // FAST corners kept per level
  std::vector<int> circle_half_width_;  // per patch row |v|: half width of the round patch
  std::vector<cv::Mat> pyramid_;        // level 0 = the frame; reused between frames
  std::vector<int> cell_first_;         // duplicate removal grid, reused between frames
  Eigen::Vector4d bounds_;
};

inline int Hamming(const cv::Mat& a, int ia, const cv::Mat& b, int ib) {
  return cv::hal::normHamming(a.ptr<uchar>(ia), b.ptr<uchar>(ib), a.cols);
}

// Matches rows idx1 of d1 to rows idx2 of d2 (empty idx = all rows). Returns
// (row in d1, row in d2) pairs passing max_hamming, the ratio test and, when
// asked, the cross-check.
std::vector<std::pair<int, int>> MatchDescriptors(const cv::Mat& d1, const std::vector<int>& idx1,
                                                  const cv::Mat& d2, const std::vector<int>& idx2,
                                                  int max_hamming, double ratio, bool cross_check);

}  // namespace s2d::vo
