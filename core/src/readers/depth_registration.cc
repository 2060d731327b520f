// Depth images of one camera seen from another (unregistered RGB-D): the
// projection itself, and the sequence wrapper that applies it to every frame.
#include <cmath>
#include <memory>
#include <mutex>
#include <utility>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/frame_readers.h"

namespace s2d {

namespace readers {

cv::Mat ProjectDepthAlongRays(const cv::Mat& depth_m, const std::vector<Eigen::Vector2f>& rays,
                              const PinholeCamera& target,
                              const Eigen::Isometry3d& target_from_depth) {
  Require(depth_m.type() == CV_32F && rays.size() == depth_m.total(),
          "ProjectDepthAlongRays: expected CV_32F depth with one ray per pixel");
  cv::Mat out(target.height(), target.width(), CV_32F, cv::Scalar(0));
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* z = depth_m.ptr<float>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      if (!(z[c] > 0)) continue;
      const Eigen::Vector2f& ray = rays[static_cast<size_t>(r) * depth_m.cols + c];
      const Eigen::Vector3d point =
          target_from_depth * Eigen::Vector3d(ray.x() * z[c], ray.y() * z[c], z[c]);
      Eigen::Vector2d px;
      if (!target.Project(point, &px)) continue;
      const int u = static_cast<int>(std::lround(px.x()));
      const int v = static_cast<int>(std::lround(px.y()));
      if (u < 0 || v < 0 || u >= out.cols || v >= out.rows) continue;
      float& dst = out.at<float>(v, u);
      const float depth = static_cast<float>(point.z());
      if (dst == 0 || depth < dst) dst = depth;  // z-buffer: nearest wins
    }
  }
  return out;
}

std::vector<Eigen::Vector2f> PixelRays(const PinholeCamera& camera) {
  std::vector<Eigen::Vector2f> rays(static_cast<size_t>(camera.width()) * camera.height());
  for (int r = 0; r < camera.height(); ++r) {
    for (int c = 0; c < camera.width(); ++c) {
      const Eigen::Vector3d p = camera.Unproject(Eigen::Vector2d(c, r), 1.0);
      rays[static_cast<size_t>(r) * camera.width() + c] = Eigen::Vector2f(p.x(), p.y());
    }
  }
  return rays;
}

namespace {

// Frames of `base` with their depth in the colour camera and their poses the
// colour camera's (SequenceOptions::depth_registration).
class RegisteredDepthSequence : public RgbdSequence {
 public:
  RegisteredDepthSequence(std::unique_ptr<RgbdSequence> base, const DepthRegistration& registration)
      : base_(std::move(base)), registration_(registration) {}
  std::string Format() const override { return base_->Format(); }
  std::string Name() const override { return base_->Name(); }
  size_t size() const override { return base_->size(); }
  RgbdFrame Frame(size_t i) const override {
    RgbdFrame frame = base_->Frame(i);
    if (!frame.depth.empty()) {
      const PinholeCamera depth_camera =
          ResolveOverride(registration_.depth_camera, frame.depth.size());
      if (depth_camera.width() != frame.depth.cols || depth_camera.height() != frame.depth.rows)
        throw Error(Name() + ": frame " + std::to_string(i) + "'s depth is " +
                    std::to_string(frame.depth.cols) + "x" + std::to_string(frame.depth.rows) +
                    ", the registration's depth camera " + std::to_string(depth_camera.width()) +
                    "x" + std::to_string(depth_camera.height()));
      frame.depth = ProjectDepthAlongRays(frame.depth, *RaysOf(depth_camera), frame.camera,
                                          registration_.depth_from_colour.inverse());
    }
    if (frame.world_from_cam)
      frame.world_from_cam = *frame.world_from_cam * registration_.depth_from_colour;
    return frame;
  }
  PinholeCamera Camera() const override { return base_->Camera(); }
  std::string CameraSource() const override {
    return base_->CameraSource() + ", depth registered into it";
  }
  bool HasGroundTruthPoses() const override { return base_->HasGroundTruthPoses(); }
  bool HasDepth() const override { return base_->HasDepth(); }

 private:
  // The depth pixels' rays, computed once per depth image size (with lens
  // distortion 300k undistortions, ~0.1 s), not per frame. Frame() may run on
  // several threads (the frame prefetcher).
  std::shared_ptr<const std::vector<Eigen::Vector2f>> RaysOf(
      const PinholeCamera& depth_camera) const {
    std::lock_guard<std::mutex> lock(rays_mutex_);
    const cv::Size size(depth_camera.width(), depth_camera.height());
    if (!rays_ || size != rays_size_) {
      rays_ = std::make_shared<const std::vector<Eigen::Vector2f>>(PixelRays(depth_camera));
      rays_size_ = size;
    }
    return rays_;
  }

  std::unique_ptr<RgbdSequence> base_;
  DepthRegistration registration_;
  mutable std::mutex rays_mutex_;
  mutable std::shared_ptr<const std::vector<Eigen::Vector2f>> rays_;
  mutable cv::Size rays_size_;
};

}  // namespace

std::unique_ptr<RgbdSequence> WithRegisteredDepth(std::unique_ptr<RgbdSequence> base,
                                                  const DepthRegistration& registration) {
  return std::make_unique<RegisteredDepthSequence>(std::move(base), registration);
}

}  // namespace readers

cv::Mat ProjectDepthIntoCamera(const cv::Mat& depth_m, const PinholeCamera& depth_camera,
                               const PinholeCamera& target,
                               const Eigen::Isometry3d& target_from_depth) {
  Require(depth_m.type() == CV_32F && depth_m.cols == depth_camera.width() &&
              depth_m.rows == depth_camera.height(),
          "ProjectDepthIntoCamera: expected CV_32F depth of the depth camera's size");
  return readers::ProjectDepthAlongRays(depth_m, readers::PixelRays(depth_camera), target,
                                        target_from_depth);
}

}  // namespace s2d
