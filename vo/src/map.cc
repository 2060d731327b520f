// The map: keyframes, landmarks, the local map around the current frame, pose records.
#include "visual_odometry_impl.h"

#include <algorithm>
#include <cmath>

#include "s2d/core/error.h"

namespace s2d {

using vo::Clock;
using vo::kDegToRad;
using vo::Median;
using vo::MsSince;

std::vector<int> VisualOdometry::Impl::SegmentKeyframes(int count) const {
  std::vector<int> ids;
  for (int i = static_cast<int>(keyframes.size()) - 1;
       i >= 0 && static_cast<int>(ids.size()) < count; --i) {
    if (keyframes[i].segment == segment) ids.push_back(i);
  }
  return ids;  // newest first
}

double VisualOdometry::Impl::DepthAt(const cv::Mat& depth, const cv::KeyPoint& kp) const {
  if (depth.empty()) return 0;
  const int x = static_cast<int>(std::lround(kp.pt.x)),
            y = static_cast<int>(std::lround(kp.pt.y));
  if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) return 0;
  const float d = depth.at<float>(y, x);
  if (!std::isfinite(d) || d < config.min_depth_m || d > config.max_depth_m) return 0;
  return d;
}

std::vector<int> VisualOdometry::Impl::MappedKeypoints(const Frame& f) const {
  std::vector<int> idx;
  for (size_t i = 0; i < f.landmark_of.size(); ++i) {
    if (f.landmark_of[i] >= 0 && landmarks.count(f.landmark_of[i]))
      idx.push_back(static_cast<int>(i));
  }
  return idx;
}

void VisualOdometry::Impl::RemoveLandmark(int64_t id) {
  auto it = landmarks.find(id);
  if (it == landmarks.end()) return;
  for (const auto& [kf, kp] : it->second.observations) {
    if (kf < static_cast<int>(keyframes.size()) && keyframes[kf].frame.landmark_of[kp] == id) {
      keyframes[kf].frame.landmark_of[kp] = -1;
    }
  }
  landmarks.erase(it);
}

Keyframe VisualOdometry::Impl::PublicKeyframe(const KeyframeData& kd) const {
  Keyframe k;
  k.frame_index = kd.frame.index;
  k.timestamp = kd.frame.timestamp;
  k.world_from_cam = kd.frame.cam_from_world.inverse();
  k.depth_scale = kd.depth_scale;
  k.rgb = kd.frame.rgb;
  for (size_t i = 0; i < kd.frame.landmark_of.size(); ++i) {
    const int64_t id = kd.frame.landmark_of[i];
    if (id < 0) continue;
    auto it = landmarks.find(id);
    if (it == landmarks.end()) continue;
    LandmarkObservation o;
    o.landmark_id = id;
    o.pixel =
        Eigen::Vector2d(kd.frame.features.keypoints[i].pt.x, kd.frame.features.keypoints[i].pt.y);
    o.pixel_sigma = 1.0 / kd.frame.features.weight[i];
    o.point_in_world = it->second.point_in_world;
    o.num_keyframes = static_cast<int>(it->second.observations.size());
    std::vector<Eigen::Vector3d> rays;
    for (const auto& [kf, kp] : it->second.observations) {
      if (kf >= static_cast<int>(keyframes.size())) continue;
      const Eigen::Vector3d centre = keyframes[kf].frame.cam_from_world.inverse().translation();
      rays.push_back((o.point_in_world - centre).normalized());
    }
    double min_cos = 1;
    for (size_t a = 0; a < rays.size(); ++a)
      for (size_t b = a + 1; b < rays.size(); ++b)
        min_cos = std::min(min_cos, rays[a].dot(rays[b]));
    o.parallax_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180 / M_PI;
    o.from_measured_depth = it->second.depth_anchored;
    k.landmarks.push_back(o);
  }
  return k;
}

int VisualOdometry::Impl::AddKeyframe(Frame frame, int tracked) {
  KeyframeData kd;
  kd.id = static_cast<int>(keyframes.size());
  kd.segment = segment;
  kd.frame = std::move(frame);
  kd.tracked = tracked;
  place_index.Add(kd.id, kd.frame.features.descriptors);
  keyframes.push_back(std::move(kd));
  ++stats.keyframes;
  return keyframes.back().id;
}

void VisualOdometry::Impl::RecordPose(const Frame& f, int ref_kf) {
  PoseRecord r;
  r.timestamp = f.timestamp;
  r.ref_kf = ref_kf;
  r.cam_from_ref = f.cam_from_world * keyframes[ref_kf].frame.cam_from_world.inverse();
  poses.push_back(r);
}

// Squared reprojection error of keypoint kp of f in units of its pixel sigma
// (coarse pyramid levels localise keypoints less precisely).
double VisualOdometry::Impl::ErrorSq(const Frame& f, int kp, const Eigen::Isometry3d& cam_from_world,
               const Eigen::Vector3d& x) const {
  const double w = f.features.weight[kp];
  return w * w * vo::ReprojectionErrorSq(cam_from_world, x, f.features.normalized[kp], fx, fy);
}

std::vector<double> VisualOdometry::Impl::LandmarkDepths(const Frame& f) const {
  std::vector<double> z;
  for (int64_t id : f.landmark_of) {
    if (id < 0) continue;
    auto it = landmarks.find(id);
    if (it == landmarks.end()) continue;
    const double d = (f.cam_from_world * it->second.point_in_world).z();
    if (d > 0) z.push_back(d);
  }
  return z;
}

double VisualOdometry::Impl::MedianSceneDepth(const Frame& f) const {
  return Median(LandmarkDepths(f));
}

std::vector<int> VisualOdometry::Impl::OldPlaceKeyframes(int kf) const {
  std::vector<int> out;
  if (config.local_map_covisible <= 0) return out;
  for (int k : CovisibleKeyframes(kf, config.ba_window + config.local_map_covisible)) {
    if (static_cast<int>(out.size()) >= config.local_map_covisible) break;
    if (k <= kf - config.loop_min_gap) out.push_back(k);
  }
  return out;
}

// Landmarks of the recent keyframes of this segment, of the last frame, of the
// old place after a loop closure and of the keyframes asked for.
std::vector<int64_t> VisualOdometry::Impl::LocalLandmarks(const Frame* extra, int num_kfs,
                                                          const std::vector<int>& also) {
  std::vector<int64_t> ids;
  const int frame_index = ++query_stamp;
  auto add = [&](int64_t id) {
    if (id < 0) return;
    auto it = landmarks.find(id);
    if (it == landmarks.end() || it->second.stamp == frame_index) return;
    it->second.stamp = frame_index;
    ids.push_back(id);
  };
  if (extra)
    for (int64_t id : extra->landmark_of) add(id);
  const std::vector<int> recent = SegmentKeyframes(num_kfs);
  for (int kf : recent) {
    for (int64_t id : keyframes[kf].frame.landmark_of) add(id);
  }
  // After a loop closure, the old place's keyframes (OldPlaceKeyframes).
  for (int kf : old_place_keyframes) {
    if (keyframes[kf].segment != segment) continue;  // a new segment started since
    for (int64_t id : keyframes[kf].frame.landmark_of) add(id);
  }
  for (int kf : also) {
    for (int64_t id : keyframes[kf].frame.landmark_of) add(id);
  }
  return ids;
}

}  // namespace s2d
