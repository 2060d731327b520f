#include "s2d/vo/visual_odometry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <future>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <unordered_map>
#include <unordered_set>

#include "visual_odometry_impl.h"
#include "s2d/core/config.h"
#include "s2d/core/error.h"

namespace s2d {

void VoConfig::Check() const {
  const char* c = "vo";
  CheckField(num_features >= 50, c, "num_features", num_features, "must be >= 50");
  CheckField(orb_levels >= 1 && orb_levels <= 16, c, "orb_levels", orb_levels,
             "must be in [1, 16]");
  CheckField(orb_scale_factor > 1.0 && orb_scale_factor <= 2.0, c, "orb_scale_factor",
             orb_scale_factor, "must be in (1, 2]");
  CheckField(orb_fast_threshold >= 1 && orb_fast_threshold <= 255, c, "orb_fast_threshold",
             orb_fast_threshold, "must be in [1, 255]");
  CheckField(orb_min_fast_threshold >= 0 && orb_min_fast_threshold <= orb_fast_threshold, c,
             "orb_min_fast_threshold", orb_min_fast_threshold,
             "must be in [0, orb_fast_threshold] (0 = no retry)");
  // An upper bound too: the bucket grid is allocated per frame.
  CheckField(bucket_cols >= 1 && bucket_cols <= 256, c, "bucket_cols", bucket_cols,
             "must be in [1, 256]");
  CheckField(bucket_rows >= 1 && bucket_rows <= 256, c, "bucket_rows", bucket_rows,
             "must be in [1, 256]");
  CheckField(max_hamming >= 1 && max_hamming <= 256, c, "max_hamming", max_hamming,
             "must be in [1, 256]");
  CheckField(ratio_test > 0 && ratio_test <= 1, c, "ratio_test", ratio_test, "must be in (0, 1]");
  CheckField(search_radius_px > 0, c, "search_radius_px", search_radius_px, "must be > 0");
  CheckField(search_radius_lost_px >= search_radius_px, c, "search_radius_lost_px",
             search_radius_lost_px, "must be >= search_radius_px");
  CheckField(init_min_matches >= 8, c, "init_min_matches", init_min_matches, "must be >= 8");
  CheckField(init_min_parallax_deg > 0, c, "init_min_parallax_deg", init_min_parallax_deg,
             "must be > 0");
  CheckField(init_min_landmarks >= 8, c, "init_min_landmarks", init_min_landmarks, "must be >= 8");
  CheckField(init_max_frames >= 1, c, "init_max_frames", init_max_frames, "must be >= 1");
  CheckField(init_depth_window_px >= 0 && init_depth_window_px <= 50, c, "init_depth_window_px",
             init_depth_window_px, "must be in [0, 50]");
  CheckField(init_depth_max_step >= 0, c, "init_depth_max_step", init_depth_max_step,
             "must be >= 0");
  CheckField(flow_window_px >= 5 && flow_window_px <= 101, c, "flow_window_px", flow_window_px,
             "must be in [5, 101]");
  CheckField(flow_levels >= 0 && flow_levels <= 8, c, "flow_levels", flow_levels,
             "must be in [0, 8]");
  CheckField(flow_max_roundtrip_px > 0, c, "flow_max_roundtrip_px", flow_max_roundtrip_px,
             "must be > 0");
  CheckField(reloc_global_every >= 1, c, "reloc_global_every", reloc_global_every, "must be >= 1");
  CheckField(reloc_ransac_iterations >= 1, c, "reloc_ransac_iterations", reloc_ransac_iterations,
             "must be >= 1");
  CheckField(local_map_covisible >= 0 && local_map_covisible <= 100, c, "local_map_covisible",
             local_map_covisible, "must be in [0, 100]");
  CheckField(loop_min_gap >= 1, c, "loop_min_gap", loop_min_gap, "must be >= 1");
  CheckField(loop_max_distance_ratio > 0, c, "loop_max_distance_ratio", loop_max_distance_ratio,
             "must be > 0");
  CheckField(loop_max_angle_deg > 0 && loop_max_angle_deg <= 180, c, "loop_max_angle_deg",
             loop_max_angle_deg, "must be in (0, 180]");
  CheckField(loop_candidates >= 1, c, "loop_candidates", loop_candidates, "must be >= 1");
  CheckField(loop_place_candidates >= 0, c, "loop_place_candidates", loop_place_candidates,
             "must be >= 0 (0 = by pose only)");
  CheckField(loop_min_inliers >= 8, c, "loop_min_inliers", loop_min_inliers, "must be >= 8");
  CheckField(loop_max_scale_change > 0, c, "loop_max_scale_change", loop_max_scale_change,
             "must be > 0");
  CheckField(ransac_threshold_px > 0, c, "ransac_threshold_px", ransac_threshold_px, "must be > 0");
  CheckField(ransac_max_iterations >= 1, c, "ransac_max_iterations", ransac_max_iterations,
             "must be >= 1");
  CheckField(ransac_probability > 0 && ransac_probability < 1, c, "ransac_probability",
             ransac_probability, "must be in (0, 1)");
  CheckField(min_triangulation_angle_deg >= 0, c, "min_triangulation_angle_deg",
             min_triangulation_angle_deg, "must be >= 0");
  CheckField(epipolar_depth_margin == 0 || epipolar_depth_margin >= 1, c, "epipolar_depth_margin",
             epipolar_depth_margin, "must be 0 (the whole line) or >= 1");
  CheckField(max_reprojection_error_px > 0, c, "max_reprojection_error_px",
             max_reprojection_error_px, "must be > 0");
  CheckField(min_landmark_observations >= 2, c, "min_landmark_observations",
             min_landmark_observations, "must be >= 2");
  CheckField(cull_after_keyframes >= 1, c, "cull_after_keyframes", cull_after_keyframes,
             "must be >= 1");
  CheckField(triangulation_neighbours >= 1, c, "triangulation_neighbours",
             triangulation_neighbours, "must be >= 1");
  CheckField(triangulation_window >= triangulation_neighbours, c, "triangulation_window",
             triangulation_window, "must be >= triangulation_neighbours");
  CheckField(fuse_neighbours >= 0 && fuse_neighbours <= 100, c, "fuse_neighbours", fuse_neighbours,
             "must be in [0, 100] (0 = off)");
  CheckField(min_depth_m > 0, c, "min_depth_m", min_depth_m, "must be > 0");
  CheckField(max_depth_m > min_depth_m, c, "max_depth_m", max_depth_m, "must be > min_depth_m");
  CheckField(min_scale_samples >= 1, c, "min_scale_samples", min_scale_samples, "must be >= 1");
  CheckField(min_tracked_inliers >= 6, c, "min_tracked_inliers", min_tracked_inliers,
             "must be >= 6");
  CheckField(motion_refine_iterations >= 0, c, "motion_refine_iterations", motion_refine_iterations,
             "must be >= 0");
  CheckField(guess_min_inlier_ratio > 0 && guess_min_inlier_ratio <= 1, c, "guess_min_inlier_ratio",
             guess_min_inlier_ratio, "must be in (0, 1]");
  CheckField(huber_px > 0, c, "huber_px", huber_px, "must be > 0");
  CheckField(motion_prior_depth_ratio >= 0 && motion_prior_depth_ratio <= 1, c,
             "motion_prior_depth_ratio", motion_prior_depth_ratio, "must be in [0, 1] (0 = off)");
  CheckField(kf_min_tracked_ratio > 0 && kf_min_tracked_ratio <= 1, c, "kf_min_tracked_ratio",
             kf_min_tracked_ratio, "must be in (0, 1]");
  CheckField(kf_max_interval >= 1, c, "kf_max_interval", kf_max_interval, "must be >= 1");
  CheckField(kf_min_interval >= 1 && kf_min_interval <= kf_max_interval, c, "kf_min_interval",
             kf_min_interval, "must be in [1, kf_max_interval]");
  CheckField(kf_min_translation_ratio > 0, c, "kf_min_translation_ratio", kf_min_translation_ratio,
             "must be > 0");
  CheckField(triangulation_max_pair_scale_error >= 0, c, "triangulation_max_pair_scale_error",
             triangulation_max_pair_scale_error, "must be >= 0 (0 = off)");
  CheckField(ba_window >= 2, c, "ba_window", ba_window, "must be >= 2");
  CheckField(ba_fixed >= 1 && ba_fixed < ba_window, c, "ba_fixed", ba_fixed,
             "must be in [1, ba_window)");
  CheckField(ba_max_observers >= 0, c, "ba_max_observers", ba_max_observers, "must be >= 0");
  CheckField(depth_prior_sigma >= 0, c, "depth_prior_sigma", depth_prior_sigma, "must be >= 0");
  CheckField(ba_iterations >= 1, c, "ba_iterations", ba_iterations, "must be >= 1");
  CheckField(reloc_min_inliers >= 6 && reloc_min_inliers <= min_tracked_inliers, c,
             "reloc_min_inliers", reloc_min_inliers, "must be in [6, min_tracked_inliers]");
  CheckField(reloc_keyframes >= 1, c, "reloc_keyframes", reloc_keyframes, "must be >= 1");
  CheckField(max_lost_before_reinit >= 1, c, "max_lost_before_reinit", max_lost_before_reinit,
             "must be >= 1");
  CheckField(random_seed >= 0, c, "random_seed", random_seed, "must be >= 0");
}

const char* TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kInitializing:
      return "initializing";
    case TrackStatus::kOk:
      return "ok";
    case TrackStatus::kLost:
      return "lost";
    case TrackStatus::kReinitialized:
      return "reinitialized";
  }
  return "?";
}

const char* TrackMethodName(TrackMethod method) {
  switch (method) {
    case TrackMethod::kNone:
      return "none";
    case TrackMethod::kMotionModel:
      return "motion model";
    case TrackMethod::kWideSearch:
      return "wide search";
    case TrackMethod::kOpticalFlow:
      return "optical flow";
    case TrackMethod::kRelocalised:
      return "relocalised";
    case TrackMethod::kBridged:
      return "bridged";
    case TrackMethod::kRepeated:
      return "repeated image";
  }
  return "?";
}

const char* MapScaleName(MapScale scale) {
  switch (scale) {
    case MapScale::kUnit:
      return "unit scale (none given)";
    case MapScale::kFirstKeyframeDepth:
      return "depth of the first keyframe";
    case MapScale::kSparseMetricDepth:
      return "sparse metric depth";
  }
  return "?";
}

using vo::Clock;
using vo::MsSince;
using vo::Median;

namespace {

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  const size_t row_bytes = a.cols * a.elemSize();
  for (int r = 0; r < a.rows; ++r) {
    if (std::memcmp(a.ptr(r), b.ptr(r), row_bytes) != 0) return false;
  }
  return true;
}

}  // namespace

TrackResult VisualOdometry::Impl::Track(const cv::Mat& image, double timestamp, const cv::Mat& metric_depth) {
  const auto t_start = Clock::now();
  if (image.empty() || image.cols != camera.width() || image.rows != camera.height()) {
    throw Error("VisualOdometry::Track: image of " + std::to_string(image.cols) + "x" +
                std::to_string(image.rows) + " but the camera is " +
                std::to_string(camera.width()) + "x" + std::to_string(camera.height()));
  }
  if (image.type() != CV_8UC3 && image.type() != CV_8UC1) {
    throw Error("VisualOdometry::Track: image must be CV_8UC3 (RGB) or CV_8UC1");
  }
  if (!metric_depth.empty() &&
      (metric_depth.type() != CV_32F || metric_depth.size() != image.size())) {
    throw Error("VisualOdometry::Track: metric_depth must be CV_32F of the image size");
  }
  if (config.ba_thread) PollBa();
  TrackResult result;
  Frame cur;
  cur.index = frame_counter++;
  cur.timestamp = timestamp;
  cur.rgb = image;
  cur.depth = metric_depth;
  auto t0 = Clock::now();
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  else
    gray = image;
  if (config.skip_repeated_images && has_map && !has_carry && last_tracked &&
      SameImage(gray, last.gray)) {
    return TrackRepeated(timestamp, t_start);
  }
  cur.features = extractor.Extract(gray);
  cur.gray = image.channels() == 3 ? gray : image.clone();  // the caller may reuse its buffer
  cur.landmark_of.assign(cur.features.size(), -1);
  result.num_features = static_cast<int>(cur.features.size());
  result.stages.features_ms = MsSince(t0);

  TrackStatus status;
  bool flow_only = false;  // pose from optical flow alone: no keyframe from this frame
  bool bridged = false;    // Bridge made this frame a keyframe already
  if (!has_map || has_carry) {
    PendingFrame pending_frame{cur.index, cur.timestamp,
                               cur.features};  // TryInitialize may take cur
    status = NoPoseStatus();
    // A lost segment still tries its old map first.
    if (has_map && Relocalize(cur, &result)) {
      status = TrackStatus::kOk;
      result.method = TrackMethod::kRelocalised;
      has_carry = false;
      init_ref.reset();
      ++stats.relocalizations;
    } else if (InitializeFromDepth(cur, &result)) {
      status = TrackStatus::kReinitialized;
    } else {
      status = TryInitialize(cur, &result);
    }
    if (status == TrackStatus::kInitializing || status == TrackStatus::kLost) {
      pending.push_back(std::move(pending_frame));
      if (static_cast<int>(pending.size()) > 3 * config.init_max_frames) pending.pop_front();
    } else if (status == TrackStatus::kOk) {
      pending.clear();  // relocalised in the old segment
    }
    if (status == TrackStatus::kReinitialized) {
      SetFlowPoints(last);
      ++stats.reinitializations;
      last_tracked = true;
      consecutive_lost = 0;
    }
  } else {
    if (last_tracked) {
      const Eigen::Isometry3d guess =
          velocity ? *velocity * last.cam_from_world : last.cam_from_world;
      const std::optional<vo::CentrePrior> prior =
          velocity ? MotionPrior(guess) : std::nullopt;
      if (TrackWithGuess(cur, guess, config.search_radius_px, config.guess_min_inlier_ratio < 1,
                         &result, prior ? &*prior : nullptr)) {
        result.method = TrackMethod::kMotionModel;
      } else if (TrackWithGuess(cur, last.cam_from_world, config.search_radius_lost_px, false,
                                &result)) {
        result.method = TrackMethod::kWideSearch;
      } else if (TrackWithFlow(cur, &result, &flow_only)) {
        result.method = TrackMethod::kOpticalFlow;
      }
    }
    if (result.method == TrackMethod::kNone) {
      if (Relocalize(cur, &result)) {
        result.method = TrackMethod::kRelocalised;
      } else if (config.bridge_losses && Bridge(cur, &result)) {
        result.method = TrackMethod::kBridged;
        bridged = true;
      }
      if (result.method != TrackMethod::kNone) ++stats.relocalizations;
    }
    const bool ok = result.method != TrackMethod::kNone;
    status = ok ? TrackStatus::kOk : TrackStatus::kLost;
  }

  if (status == TrackStatus::kOk) {
    // Repeated images between last and cur do not count: the stream stalled.
    if (last_tracked && cur.index == last.index + 1 + repeats_since_last) {
      velocity = cur.cam_from_world * last.cam_from_world.inverse();
    } else {
      velocity.reset();
    }
    if (!flow_only && !bridged && NeedKeyframe(cur, result.num_inliers))
      InsertKeyframe(cur, result.num_inliers, &result);
    RecordPose(cur, static_cast<int>(keyframes.size()) - 1);
    SetFlowPoints(cur);
    last = std::move(cur);
    last_tracked = true;
    last_inliers = result.num_inliers;
    consecutive_lost = 0;
  } else if (status == TrackStatus::kLost) {
    result.num_inliers = 0;
    ++consecutive_lost;
    if (last_tracked) {
      carry_world_from_cam = last.cam_from_world.inverse();
      carry_median_depth = MedianSceneDepth(last);
    }
    last_tracked = false;
    velocity.reset();
    const bool keep_metric_map = map_is_metric && metric_depth.empty();
    if (consecutive_lost >= config.max_lost_before_reinit && !has_carry && !keep_metric_map) {
      has_carry = true;  // start a new segment anchored at the last tracked pose
      init_ref.reset();
    }
  }

  repeats_since_last = 0;
  result.status = status;
  if (result.HasPose()) {
    result.world_from_cam =
        (status == TrackStatus::kOk ? last : keyframes.back().frame).cam_from_world.inverse();
    if (!result.world_from_cam.matrix().allFinite()) {
      result.world_from_cam = Eigen::Isometry3d::Identity();
    }
  }
  result.elapsed_ms = MsSince(t_start);
  ++stats.frames;
  switch (status) {
    case TrackStatus::kOk:
      ++stats.ok;
      break;
    case TrackStatus::kLost:
      ++stats.lost;
      break;
    case TrackStatus::kInitializing:
      ++stats.initializing;
      break;
    case TrackStatus::kReinitialized:
      break;
  }
  t_features.push_back(result.stages.features_ms);
  t_matching.push_back(result.stages.matching_ms);
  t_pose.push_back(result.stages.pose_ms);
  t_mapping.push_back(result.stages.mapping_ms);
  t_total.push_back(result.elapsed_ms);
  t_tracking.push_back(result.stages.features_ms + result.stages.matching_ms +
                       result.stages.pose_ms);
  return result;
}

// The previous frame's pose, recorded against the same keyframe so that BA
// moves both. Left out of the timing medians: nothing was tracked.
TrackResult VisualOdometry::Impl::TrackRepeated(double timestamp, Clock::time_point t_start) {
  Frame record;
  record.timestamp = timestamp;
  record.cam_from_world = last.cam_from_world;
  RecordPose(record, static_cast<int>(keyframes.size()) - 1);
  ++repeats_since_last;
  ++stats.frames;
  ++stats.ok;
  ++stats.repeated;
  TrackResult result;
  result.status = TrackStatus::kOk;
  result.method = TrackMethod::kRepeated;
  result.world_from_cam = last.cam_from_world.inverse();
  result.num_inliers = last_inliers;
  result.num_features = static_cast<int>(last.features.size());
  result.elapsed_ms = MsSince(t_start);
  return result;
}

VisualOdometry::VisualOdometry(const PinholeCamera& camera, const VoConfig& config) {
  config.Check();
  if (!camera.IsValid()) throw Error("VisualOdometry: invalid camera " + camera.ToString());
  impl_ = std::make_unique<Impl>(camera, config);
}

VisualOdometry::~VisualOdometry() {
  if (impl_ && impl_->ba_future.valid()) impl_->ba_future.wait();
}

TrackResult VisualOdometry::Track(const cv::Mat& rgb, double timestamp,
                                  const cv::Mat& metric_depth) {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  return impl_->Track(rgb, timestamp, metric_depth);
}

std::vector<Keyframe> VisualOdometry::Keyframes() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  std::vector<Keyframe> out;
  for (const vo::KeyframeData& k : impl_->keyframes) out.push_back(impl_->PublicKeyframe(k));
  return out;
}

double VisualOdometry::GlobalBundleAdjust(int iterations) {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  impl_->WaitBa();
  return impl_->GlobalBa(iterations, /*record_time=*/false);
}

double VisualOdometry::EstimateFocalScale(int iterations) const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  const_cast<Impl*>(impl_.get())->WaitBa();
  return impl_->FocalScale(iterations);
}

Trajectory VisualOdometry::TrajectoryEstimate() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  const_cast<Impl*>(impl_.get())->WaitBa();
  Trajectory t;
  for (const vo::PoseRecord& r : impl_->poses) {
    StampedPose s;
    s.timestamp = r.timestamp;
    const Eigen::Isometry3d cam_from_world =
        r.cam_from_ref * impl_->keyframes[r.ref_kf].frame.cam_from_world;
    s.world_from_cam = cam_from_world.inverse();
    if (!s.world_from_cam.matrix().allFinite()) continue;
    t.push_back(s);
  }
  std::stable_sort(t.begin(), t.end(), [](const StampedPose& a, const StampedPose& b) {
    return a.timestamp < b.timestamp;
  });
  return t;
}

std::vector<Eigen::Vector3d> VisualOdometry::Landmarks() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  std::vector<Eigen::Vector3d> out;
  for (const auto& [id, l] : impl_->landmarks) {
    if (l.point_in_world.allFinite()) out.push_back(l.point_in_world);
  }
  return out;
}

MapScale VisualOdometry::Scale() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  return impl_->map_scale;
}

std::string VisualOdometry::ScaleSource() const { return MapScaleName(Scale()); }

void VisualOdometry::SetKeyframeCallback(std::function<void(const Keyframe&)> callback) {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  impl_->callback = std::move(callback);
}

VoStatistics VisualOdometry::Statistics() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  VoStatistics s = impl_->stats;
  s.landmarks = static_cast<int>(impl_->landmarks.size());
  s.median.features_ms = Median(impl_->t_features);
  s.median.matching_ms = Median(impl_->t_matching);
  s.median.pose_ms = Median(impl_->t_pose);
  s.median.mapping_ms = Median(impl_->t_mapping);
  s.median.ba_ms = Median(impl_->t_ba);
  s.median_total_ms = Median(impl_->t_total);
  s.median_tracking_ms = Median(impl_->t_tracking);
  return s;
}

const VoConfig& VisualOdometry::config() const { return impl_->config; }

}  // namespace s2d
