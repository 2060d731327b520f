#pragma once
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/camera.h"

namespace s2d {

// One RGB-D frame. Depth images are CV_32F metres, 0 = no measurement.
struct RgbdFrame {
  double timestamp = 0;                  // seconds
  std::string name;                      // e.g. the colour file's stem
  cv::Mat rgb;                           // CV_8UC3, RGB channel order
  cv::Mat depth;                         // CV_32F metres, 0 = none; empty if the sequence has none
  PinholeCamera camera;                  // intrinsics of rgb (and depth, registered to rgb)
  std::optional<Eigen::Isometry3d> world_from_cam;  // ground-truth pose, if the dataset has one
  cv::Mat sparse_depth;                  // CV_32F metres, 0 = none (e.g. LiDAR); may be empty
};

}  // namespace s2d
