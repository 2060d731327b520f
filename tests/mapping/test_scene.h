#pragma once
// A tiny analytic scene for mapping tests: a closed box room with a sphere,
// ray-cast per pixel, so every map point can be checked against the true surface.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/camera.h"
#include "s2d/mapping/dense_map.h"

namespace s2d::testing {

struct BoxRoom {
  Eigen::Vector3d lo{-2.0, -1.5, -1.0};
  Eigen::Vector3d hi{2.0, 1.5, 4.0};
  Eigen::Vector3d sphere_center{0.4, 0.3, 2.0};
  double sphere_radius = 0.5;

  // Distance along a unit world ray from inside the room to the first surface.
  double Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double t = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      if (std::abs(d[k]) < 1e-12) continue;
      const double t_lo = (lo[k] - o[k]) / d[k], t_hi = (hi[k] - o[k]) / d[k];
      if (t_lo > 0) t = std::min(t, t_lo);
      if (t_hi > 0) t = std::min(t, t_hi);
    }
    const Eigen::Vector3d oc = o - sphere_center;
    const double b = oc.dot(d), c = oc.squaredNorm() - sphere_radius * sphere_radius;
    const double disc = b * b - c;
    if (disc >= 0) {
      const double ts = -b - std::sqrt(disc);
      if (ts > 0) t = std::min(t, ts);
    }
    return t;
  }
  double DistanceToSurface(const Eigen::Vector3d& p) const {
    double d = std::abs((p - sphere_center).norm() - sphere_radius);
    for (int k = 0; k < 3; ++k) d = std::min({d, std::abs(p[k] - lo[k]), std::abs(p[k] - hi[k])});
    return d;
  }
  static cv::Vec3b Color(const Eigen::Vector3d& p) {
    // Offset by half a square so that no wall lies on a checker edge.
    const int checker = (static_cast<int>(std::floor(p.x() * 4 + 0.5)) +
                         static_cast<int>(std::floor(p.y() * 4 + 0.5)) +
                         static_cast<int>(std::floor(p.z() * 4 + 0.5))) & 1;
    return checker ? cv::Vec3b(220, 80, 40) : cv::Vec3b(40, 120, 220);
  }

  // Exact z-depth and colour of every pixel (distortion honoured via Unproject).
  KeyframeDepth Render(const PinholeCamera& camera, const Eigen::Isometry3d& world_from_cam) const {
    KeyframeDepth kf;
    kf.camera = camera;
    kf.world_from_cam = world_from_cam;
    kf.depth = cv::Mat(camera.height(), camera.width(), CV_32F, cv::Scalar(0));
    kf.rgb = cv::Mat(camera.height(), camera.width(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int v = 0; v < camera.height(); ++v) {
      for (int u = 0; u < camera.width(); ++u) {
        const Eigen::Vector3d ray_in_cam = camera.Unproject(Eigen::Vector2d(u, v), 1.0);
        const Eigen::Vector3d dir = (world_from_cam.rotation() * ray_in_cam).normalized();
        const double t = Cast(world_from_cam.translation(), dir);
        if (!std::isfinite(t)) continue;
        const double z = t / ray_in_cam.norm();  // z-depth: ray_in_cam has z = 1
        kf.depth.at<float>(v, u) = static_cast<float>(z);
        kf.rgb.at<cv::Vec3b>(v, u) = Color(world_from_cam.translation() + t * dir);
      }
    }
    return kf;
  }
};

// A camera looking along +z from `position`, yawed by `yaw_rad` about y.
inline Eigen::Isometry3d PoseAt(const Eigen::Vector3d& position, double yaw_rad) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

}  // namespace s2d::testing
