#include "s2d/core/camera.h"

#include <cmath>
#include <sstream>

#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace s2d {

PinholeCamera::PinholeCamera(double fx, double fy, double cx, double cy, int width,
                             int height, Distortion distortion)
    : fx_(fx), fy_(fy), cx_(cx), cy_(cy), width_(width), height_(height),
      distortion_(distortion) {}

PinholeCamera PinholeCamera::NyuColor() {
  Distortion d;
  d.k1 = 2.0796615318809061e-01;
  d.k2 = -5.8613825163911781e-01;
  d.p1 = 7.2231363135888329e-04;
  d.p2 = 1.0479627195765181e-03;
  d.k3 = 4.9856986684705107e-01;
  return PinholeCamera(5.1885790117450188e+02, 5.1946961112127485e+02,
                       3.2558244941119034e+02, 2.5373616633400465e+02, 640, 480, d);
}

PinholeCamera PinholeCamera::NyuColorUndistorted() { return NyuColor().WithoutDistortion(); }

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1;
  return k;
}

cv::Mat PinholeCamera::KMat() const {
  return (cv::Mat_<double>(3, 3) << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1);
}

cv::Mat PinholeCamera::DistortionMat() const {
  const Distortion& d = distortion_;
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& n) const {
  if (distortion_.IsZero()) return n;
  const Distortion& d = distortion_;
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double xd = x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x);
  const double yd = y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y;
  return {xd, yd};
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& dn) const {
  if (distortion_.IsZero()) return dn;
  // Gauss-Newton on Distort(n) = dn with a numeric Jacobian; converges in a few
  // steps for the distortion of real lenses (fixed-point iteration diverges for
  // NYU's strong k2/k3 near the corners).
  Eigen::Vector2d n = dn;
  for (int iter = 0; iter < 20; ++iter) {
    const Eigen::Vector2d r = Distort(n) - dn;
    if (r.squaredNorm() < 1e-24) break;
    const double h = 1e-7;
    Eigen::Matrix2d j;
    j.col(0) = (Distort(n + Eigen::Vector2d(h, 0)) - Distort(n)) / h;
    j.col(1) = (Distort(n + Eigen::Vector2d(0, h)) - Distort(n)) / h;
    n -= j.inverse() * r;
  }
  return n;
}

bool PinholeCamera::Project(const Eigen::Vector3d& p, Eigen::Vector2d* pixel) const {
  if (!(p.z() > 0)) return false;
  const Eigen::Vector2d d = Distort(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
  *pixel = Eigen::Vector2d(fx_ * d.x() + cx_, fy_ * d.y() + cy_);
  return true;
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p) const {
  Eigen::Vector2d pixel(std::nan(""), std::nan(""));
  Project(p, &pixel);
  return pixel;
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& pixel, double depth) const {
  const Eigen::Vector2d n =
      Undistort(Eigen::Vector2d((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_));
  return Eigen::Vector3d(n.x() * depth, n.y() * depth, depth);
}

Eigen::Vector3d PinholeCamera::Bearing(const Eigen::Vector2d& pixel) const {
  return Unproject(pixel, 1.0).normalized();
}

Eigen::Vector2d PinholeCamera::UndistortPixel(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n =
      Undistort(Eigen::Vector2d((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_));
  return {fx_ * n.x() + cx_, fy_ * n.y() + cy_};
}

PinholeCamera PinholeCamera::Resized(int width, int height) const {
  // cv::resize maps destination pixel centre u' to source (u' + 0.5) / s - 0.5.
  const double sx = static_cast<double>(width) / width_;
  const double sy = static_cast<double>(height) / height_;
  return PinholeCamera(fx_ * sx, fy_ * sy, (cx_ + 0.5) * sx - 0.5, (cy_ + 0.5) * sy - 0.5,
                       width, height, distortion_);
}

PinholeCamera PinholeCamera::Cropped(int x0, int y0, int width, int height) const {
  return PinholeCamera(fx_, fy_, cx_ - x0, cy_ - y0, width, height, distortion_);
}

PinholeCamera PinholeCamera::CenterCropped(int width, int height) const {
  return Cropped(CenterCropOffset(width_, width), CenterCropOffset(height_, height), width,
                 height);
}

PinholeCamera PinholeCamera::WithoutDistortion() const {
  return PinholeCamera(fx_, fy_, cx_, cy_, width_, height_);
}

cv::Mat PinholeCamera::UndistortImage(const cv::Mat& image, bool nearest) const {
  if (!HasDistortion()) return image.clone();
  cv::Mat map1, map2;
  cv::initUndistortRectifyMap(KMat(), DistortionMat(), cv::Mat(), KMat(),
                              cv::Size(width_, height_), CV_32FC1, map1, map2);
  cv::Mat out;
  cv::remap(image, out, map1, map2, nearest ? cv::INTER_NEAREST : cv::INTER_LINEAR,
            cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

std::string PinholeCamera::ToString() const {
  std::ostringstream s;
  s << width_ << "x" << height_ << " fx=" << fx_ << " fy=" << fy_ << " cx=" << cx_
    << " cy=" << cy_;
  if (HasDistortion()) {
    const Distortion& d = distortion_;
    s << " k1=" << d.k1 << " k2=" << d.k2 << " p1=" << d.p1 << " p2=" << d.p2
      << " k3=" << d.k3;
  }
  return s.str();
}

}  // namespace s2d
