#pragma once
// Pinhole camera with optional Brown-Conrady distortion (OpenCV's model,
// coefficients k1 k2 p1 p2 k3). Pixel convention: OpenCV's, the centre of the
// top-left pixel is (0, 0).
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

namespace s2d {

struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

class PinholeCamera {
 public:
  PinholeCamera() = default;
  PinholeCamera(double fx, double fy, double cx, double cy, int width, int height,
                Distortion distortion = {});

  // NYU Depth v2 Kinect colour camera (toolbox camera_params.m), 640x480.
  static PinholeCamera NyuColor();
  // The same intrinsics without distortion: what the authors' preprocessing assumes
  // for the (already undistorted) labelled frames and the HDF5 files.
  static PinholeCamera NyuColorUndistorted();

  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const Distortion& distortion() const { return distortion_; }
  bool HasDistortion() const { return !distortion_.IsZero(); }
  bool IsValid() const { return fx_ != 0 && fy_ != 0 && width_ > 0 && height_ > 0; }

  Eigen::Matrix3d K() const;
  cv::Mat KMat() const;           // CV_64F 3x3
  cv::Mat DistortionMat() const;  // CV_64F 1x5: k1 k2 p1 p2 k3

  // Camera-frame point -> pixel (with distortion). Points with z <= 0 give false.
  bool Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) const;
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const;
  // Pixel + depth (z, metres) -> camera-frame point (distortion removed).
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth) const;
  // Unit bearing vector through a (distorted) pixel.
  Eigen::Vector3d Bearing(const Eigen::Vector2d& pixel) const;

  // Normalised image coordinates (x/z, y/z) <-> distorted normalised coordinates.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted_normalized) const;
  // Distorted pixel -> pixel of the same camera without distortion.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& pixel) const;

  // The same camera after cv::resize to width x height (half-pixel convention).
  PinholeCamera Resized(int width, int height) const;
  // The camera seeing the sub-image [x0, x0 + width) x [y0, y0 + height).
  PinholeCamera Cropped(int x0, int y0, int width, int height) const;
  // Crop of width x height centred as the authors' centre crop (floor of the margin / 2).
  PinholeCamera CenterCropped(int width, int height) const;
  // The same intrinsics with distortion dropped (for an image undistorted with
  // UndistortImage()).
  PinholeCamera WithoutDistortion() const;

  // Undistorts an image of this camera into WithoutDistortion() (bilinear for
  // colour, nearest for depth when `nearest` is true).
  cv::Mat UndistortImage(const cv::Mat& image, bool nearest = false) const;

  std::string ToString() const;

 private:
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
  int width_ = 0, height_ = 0;
  Distortion distortion_;
};

// Top-left corner of a centre crop of `crop` pixels out of `full` pixels.
inline int CenterCropOffset(int full, int crop) { return (full - crop) / 2; }

}  // namespace s2d
