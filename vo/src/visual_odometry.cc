#include "s2d/vo/visual_odometry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <future>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <unordered_map>
#include <unordered_set>

#include "geometry.h"
#include "orb_features.h"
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
  CheckField(bucket_cols >= 1, c, "bucket_cols", bucket_cols, "must be >= 1");
  CheckField(bucket_rows >= 1, c, "bucket_rows", bucket_rows, "must be >= 1");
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
  CheckField(ransac_threshold_px > 0, c, "ransac_threshold_px", ransac_threshold_px, "must be > 0");
  CheckField(ransac_max_iterations >= 1, c, "ransac_max_iterations", ransac_max_iterations,
             "must be >= 1");
  CheckField(ransac_probability > 0 && ransac_probability < 1, c, "ransac_probability",
             ransac_probability, "must be in (0, 1)");
  CheckField(min_triangulation_angle_deg >= 0, c, "min_triangulation_angle_deg",
             min_triangulation_angle_deg, "must be >= 0");
  CheckField(max_reprojection_error_px > 0, c, "max_reprojection_error_px",
             max_reprojection_error_px, "must be > 0");
  CheckField(min_landmark_observations >= 2, c, "min_landmark_observations",
             min_landmark_observations, "must be >= 2");
  CheckField(cull_after_keyframes >= 1, c, "cull_after_keyframes", cull_after_keyframes,
             "must be >= 1");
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
  CheckField(kf_min_tracked_ratio > 0 && kf_min_tracked_ratio <= 1, c, "kf_min_tracked_ratio",
             kf_min_tracked_ratio, "must be in (0, 1]");
  CheckField(kf_max_interval >= 1, c, "kf_max_interval", kf_max_interval, "must be >= 1");
  CheckField(kf_min_interval >= 1 && kf_min_interval <= kf_max_interval, c, "kf_min_interval",
             kf_min_interval, "must be in [1, kf_max_interval]");
  CheckField(kf_min_translation_ratio > 0, c, "kf_min_translation_ratio", kf_min_translation_ratio,
             "must be > 0");
  CheckField(ba_window >= 2, c, "ba_window", ba_window, "must be >= 2");
  CheckField(ba_fixed >= 1 && ba_fixed < ba_window, c, "ba_fixed", ba_fixed,
             "must be in [1, ba_window)");
  CheckField(ba_max_observers >= 0, c, "ba_max_observers", ba_max_observers, "must be >= 0");
  CheckField(depth_prior_sigma >= 0, c, "depth_prior_sigma", depth_prior_sigma, "must be >= 0");
  CheckField(ba_iterations >= 1, c, "ba_iterations", ba_iterations, "must be >= 1");
  CheckField(reloc_keyframes >= 1, c, "reloc_keyframes", reloc_keyframes, "must be >= 1");
  CheckField(max_lost_before_reinit >= 1, c, "max_lost_before_reinit", max_lost_before_reinit,
             "must be >= 1");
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

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

constexpr double kDegToRad = M_PI / 180.0;

struct Frame {
  int index = -1;
  double timestamp = 0;
  vo::Features features;
  std::vector<int64_t> landmark_of;  // per keypoint, -1 = none
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
  cv::Mat rgb;    // owned copy (kept for keyframes)
  cv::Mat depth;  // metric depth given with this frame, may be empty
};

struct KeyframeData {
  int id = 0;
  int segment = 0;
  Frame frame;
  int tracked = 0;  // landmarks tracked when inserted
};

struct Landmark {
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  cv::Mat descriptor;                             // 1 x 32
  std::vector<std::pair<int, int>> observations;  // (keyframe id, keypoint)
  int created_kf = 0;
  int segment = 0;
  int visible = 0;  // times it projected into a tracked frame
  int found = 0;    // times it was a pose inlier
  int stamp = -1;   // frame index of the last local-map query (dedup)
};

// A tracked frame's pose relative to its reference keyframe, so that BA moves it too.
struct PoseRecord {
  double timestamp = 0;
  int ref_kf = 0;
  Eigen::Isometry3d cam_from_ref = Eigen::Isometry3d::Identity();
};

// Snapshot of a local BA, solved on the tracking thread or on its own thread.
struct BaJob {
  vo::BaProblem problem;
  std::vector<int> kf_ids;
  std::vector<int64_t> landmark_ids;
  double ms = 0;
};

// Best and second-best descriptor distance over a candidate set: a match must
// pass the absolute distance cap and the ratio test against the runner-up.
struct BestTwoMatches {
  static constexpr int kNone = 1 << 20;
  int best = kNone, second = kNone, index = -1;
  void Offer(int distance, int candidate) {
    if (distance < best) {
      second = best;
      best = distance;
      index = candidate;
    } else if (distance < second) {
      second = distance;
    }
  }
  bool Accepted(int max_hamming, double ratio_test) const {
    return index >= 0 && best <= max_hamming && !(second < kNone && best >= ratio_test * second);
  }
};

}  // namespace

struct VisualOdometry::Impl {
  Impl(const PinholeCamera& cam, const VoConfig& cfg)
      : camera(cam), config(cfg), extractor(cam, cfg) {
    fx = camera.fx();
    fy = camera.fy();
    ransac.threshold_px = config.ransac_threshold_px;
    ransac.focal_px = 0.5 * (fx + fy);
    ransac.max_iterations = config.ransac_max_iterations;
    ransac.probability = config.ransac_probability;
  }

  PinholeCamera camera;
  VoConfig config;
  vo::FeatureExtractor extractor;
  vo::RansacOptions ransac;
  double fx = 1, fy = 1;

  mutable std::recursive_mutex mutex;
  std::function<void(const Keyframe&)> callback;

  // Map.
  std::vector<KeyframeData> keyframes;  // index = id
  std::unordered_map<int64_t, Landmark> landmarks;
  int64_t next_landmark_id = 0;
  int segment = -1;  // current map segment (-1 = none yet)
  bool has_map = false;

  // Initialisation.
  bool has_init_ref = false;
  Frame init_ref;
  bool has_carry = false;  // re-initialisation: anchor the new segment here
  Eigen::Isometry3d carry_world_from_cam = Eigen::Isometry3d::Identity();
  double carry_median_depth = 0;
  std::string scale_source = "unit scale (none given)";

  // Tracking.
  bool last_tracked = false;
  Frame last;
  bool has_velocity = false;
  Eigen::Isometry3d velocity = Eigen::Isometry3d::Identity();  // cur_from_prev
  int consecutive_lost = 0;
  int frame_counter = 0;
  int query_stamp = 0;
  std::vector<PoseRecord> poses;
  // Frames without a pose while (re)initialising, localised once the map exists.
  struct PendingFrame {
    int index = 0;
    double timestamp = 0;
    vo::Features features;
  };
  std::deque<PendingFrame> pending;

  // Asynchronous BA.
  std::future<BaJob> ba_future;

  // Statistics.
  VoStatistics stats;
  std::vector<double> t_features, t_matching, t_pose, t_mapping, t_ba, t_total, t_tracking;

  // ---------------------------------------------------------------- helpers
  std::vector<int> SegmentKeyframes(int count) const {
    std::vector<int> ids;
    for (int i = static_cast<int>(keyframes.size()) - 1;
         i >= 0 && static_cast<int>(ids.size()) < count; --i) {
      if (keyframes[i].segment == segment) ids.push_back(i);
    }
    return ids;  // newest first
  }

  double DepthAt(const cv::Mat& depth, const cv::KeyPoint& kp) const {
    if (depth.empty()) return 0;
    const int x = static_cast<int>(std::lround(kp.pt.x)),
              y = static_cast<int>(std::lround(kp.pt.y));
    if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) return 0;
    const float d = depth.at<float>(y, x);
    if (!std::isfinite(d) || d < config.min_depth_m || d > config.max_depth_m) return 0;
    return d;
  }

  void RemoveLandmark(int64_t id) {
    auto it = landmarks.find(id);
    if (it == landmarks.end()) return;
    for (const auto& [kf, kp] : it->second.observations) {
      if (kf < static_cast<int>(keyframes.size()) && keyframes[kf].frame.landmark_of[kp] == id) {
        keyframes[kf].frame.landmark_of[kp] = -1;
      }
    }
    landmarks.erase(it);
  }

  Keyframe PublicKeyframe(const KeyframeData& kd) const {
    Keyframe k;
    k.frame_index = kd.frame.index;
    k.timestamp = kd.frame.timestamp;
    k.world_from_cam = kd.frame.cam_from_world.inverse();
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
      k.landmarks.push_back(o);
    }
    return k;
  }

  int AddKeyframe(Frame frame, int tracked) {
    KeyframeData kd;
    kd.id = static_cast<int>(keyframes.size());
    kd.segment = segment;
    kd.frame = std::move(frame);
    kd.tracked = tracked;
    keyframes.push_back(std::move(kd));
    ++stats.keyframes;
    return keyframes.back().id;
  }

  void RecordPose(const Frame& f, int ref_kf) {
    PoseRecord r;
    r.timestamp = f.timestamp;
    r.ref_kf = ref_kf;
    r.cam_from_ref = f.cam_from_world * keyframes[ref_kf].frame.cam_from_world.inverse();
    poses.push_back(r);
  }

  // Squared reprojection error of keypoint kp of f in units of its pixel sigma
  // (coarse pyramid levels localise keypoints less precisely).
  double ErrorSq(const Frame& f, int kp, const Eigen::Isometry3d& cam_from_world,
                 const Eigen::Vector3d& x) const {
    const double w = f.features.weight[kp];
    return w * w * vo::ReprojectionErrorSq(cam_from_world, x, f.features.normalized[kp], fx, fy);
  }

  double MedianSceneDepth(const Frame& f) const {
    std::vector<double> z;
    for (int64_t id : f.landmark_of) {
      if (id < 0) continue;
      auto it = landmarks.find(id);
      if (it == landmarks.end()) continue;
      const double d = (f.cam_from_world * it->second.point_in_world).z();
      if (d > 0) z.push_back(d);
    }
    return Median(z);
  }

  // ---------------------------------------------------------------- init
  TrackStatus NoPoseStatus() const {
    return has_map ? TrackStatus::kLost : TrackStatus::kInitializing;
  }

  int CountDepthSamples(const Frame& f) const {
    if (f.depth.empty()) return 0;
    int n = 0;
    for (const cv::KeyPoint& kp : f.features.keypoints) n += DepthAt(f.depth, kp) > 0;
    return n;
  }

  vo::RelativePoseResult RelativePoseFromDepth(const std::vector<std::pair<int, int>>& matches,
                                               const std::vector<Eigen::Vector3d>& b1,
                                               const std::vector<Eigen::Vector3d>& b2,
                                               const Frame& cur) const {
    vo::RelativePoseResult out;
    out.inliers.assign(matches.size(), 0);
    std::vector<Eigen::Vector3d> bearings, points;
    std::vector<size_t> which;
    for (size_t m = 0; m < matches.size(); ++m) {
      const int i = matches[m].first;
      const double d = DepthAt(init_ref.depth, init_ref.features.keypoints[i]);
      if (d <= 0) continue;
      const Eigen::Vector2d& n = init_ref.features.normalized[i];
      points.push_back(d * Eigen::Vector3d(n.x(), n.y(), 1.0));  // in the reference camera
      bearings.push_back(b2[m]);
      which.push_back(m);
    }
    const vo::AbsolutePoseResult abs = vo::EstimateAbsolutePose(bearings, points, ransac);
    if (!abs.success) return out;
    Eigen::Isometry3d pose = abs.cam_from_world;
    std::vector<Eigen::Vector3d> p_in;
    std::vector<Eigen::Vector2d> n_in;
    for (size_t k = 0; k < which.size(); ++k) {
      if (!abs.inliers[k]) continue;
      p_in.push_back(points[k]);
      n_in.push_back(cur.features.normalized[matches[which[k]].second]);
    }
    vo::RefinePose(p_in, n_in, fx, fy, config.huber_px, config.motion_refine_iterations, &pose);
    // Inliers among all matches (with or without depth): epipolar distance.
    const Eigen::Vector3d t = pose.translation();
    if (!(t.norm() > 1e-9)) return out;
    Eigen::Matrix3d tx;
    tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
    const Eigen::Matrix3d e = tx * pose.rotation();
    const double max_dist = config.ransac_threshold_px / (0.5 * (fx + fy));
    for (size_t m = 0; m < matches.size(); ++m) {
      const Eigen::Vector3d x1 = b1[m] / b1[m].z(), x2 = b2[m] / b2[m].z();
      const Eigen::Vector3d l = e * x1;
      const double norm = std::hypot(l.x(), l.y());
      if (norm > 1e-12 && std::abs(x2.dot(l)) <= max_dist * norm) {
        out.inliers[m] = 1;
        ++out.num_inliers;
      }
    }
    out.cam2_from_cam1 = pose;
    out.success = out.num_inliers >= 8;
    return out;
  }

  void SetInitRef(Frame&& f) {
    init_ref = std::move(f);
    init_ref.rgb = init_ref.rgb.clone();
    init_ref.depth = init_ref.depth.clone();  // the caller may reuse its buffers
    has_init_ref = true;
  }

  TrackStatus TryInitialize(Frame& cur, TrackResult* result) {
    const auto t0 = Clock::now();
    if (static_cast<int>(cur.features.size()) < config.init_min_matches) {
      return NoPoseStatus();  // black / textureless: wait (keep the reference)
    }
    if (!has_init_ref) {
      SetInitRef(std::move(cur));
      return NoPoseStatus();
    }
    const int waited = cur.index - init_ref.index;
    // A reference with metric depth is the scale of the whole map: keep it
    // while it still matches, however long the parallax takes to come.
    const bool ref_has_depth = CountDepthSamples(init_ref) >= config.min_scale_samples;
    auto replace_ref = [&]() {
      if (waited >= config.init_max_frames && !ref_has_depth) SetInitRef(std::move(cur));
      return NoPoseStatus();
    };
    const auto matches =
        vo::MatchDescriptors(init_ref.features.descriptors, {}, cur.features.descriptors, {},
                             config.max_hamming, config.ratio_test, config.cross_check);
    result->stages.matching_ms += MsSince(t0);
    const auto t1 = Clock::now();
    if (static_cast<int>(matches.size()) < config.init_min_matches) {
      // Too few matches to the reference: the view changed, start over from here.
      SetInitRef(std::move(cur));
      return NoPoseStatus();
    }
    std::vector<double> disp;
    std::vector<Eigen::Vector3d> b1, b2;
    for (const auto& [i, j] : matches) {
      disp.push_back((init_ref.features.undistorted_px[i] - cur.features.undistorted_px[j]).norm());
      b1.push_back(init_ref.features.bearings[i]);
      b2.push_back(cur.features.bearings[j]);
    }
    if (Median(disp) < 3 * config.ransac_threshold_px) return replace_ref();
    // With metric depth on the reference the pair's pose is an absolute-pose
    // problem (P3P on the back-projected points): no planar ambiguity, no
    // rotation / translation trade-off on a short baseline. Else five-point.
    const vo::RelativePoseResult rel = ref_has_depth ? RelativePoseFromDepth(matches, b1, b2, cur)
                                                     : vo::EstimateRelativePose(b1, b2, ransac);
    if (!rel.success || rel.num_inliers < config.init_min_landmarks) return replace_ref();
    const Eigen::Isometry3d cam1 = Eigen::Isometry3d::Identity();
    const Eigen::Isometry3d cam2 = rel.cam2_from_cam1;
    // Triangulate, then a two-view BA (camera 1 fixed) to polish the pair.
    vo::BaProblem ba;
    ba.cam_from_world = {cam1, cam2};
    ba.camera_fixed = {1, 0};
    std::vector<std::pair<int, int>> kept;
    std::vector<double> parallax;  // of every inlier in front of both cameras
    const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
    for (size_t m = 0; m < matches.size(); ++m) {
      if (!rel.inliers[m]) continue;
      const auto [i, j] = matches[m];
      Eigen::Vector3d x;
      if (!vo::Triangulate(cam1, cam2, init_ref.features.normalized[i], cur.features.normalized[j],
                           &x))
        continue;
      if (x.z() <= 0 || (cam2 * x).z() <= 0) continue;
      const double angle = vo::ParallaxAngle(cam1, cam2, x);
      parallax.push_back(angle);
      if (angle < config.min_triangulation_angle_deg * kDegToRad) continue;
      if (ErrorSq(init_ref, i, cam1, x) > max_err2 || ErrorSq(cur, j, cam2, x) > max_err2) continue;
      const int p = static_cast<int>(ba.points_in_world.size());
      ba.points_in_world.push_back(x);
      ba.observations.push_back(
          {0, p, init_ref.features.normalized[i], init_ref.features.weight[i]});
      ba.observations.push_back({1, p, cur.features.normalized[j], cur.features.weight[j]});
      kept.push_back({i, j});
    }
    // Degenerate pairs (little parallax, planar ambiguity) triangulate few points.
    if (static_cast<int>(kept.size()) < config.init_min_landmarks ||
        static_cast<int>(kept.size()) < rel.num_inliers / 2) {
      return replace_ref();
    }
    if (Median(parallax) < config.init_min_parallax_deg * kDegToRad) return replace_ref();
    // The five-point model can invent parallax on a near-rotation pair: measure
    // it model-free, after removing the best pure rotation (Arun / Kabsch).
    {
      Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
      for (size_t m = 0; m < matches.size(); ++m) {
        if (rel.inliers[m]) h += b2[m] * b1[m].transpose();
      }
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
      d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
      const Eigen::Matrix3d r21 = svd.matrixU() * d * svd.matrixV().transpose();
      std::vector<double> residual;
      for (size_t m = 0; m < matches.size(); ++m) {
        if (rel.inliers[m])
          residual.push_back(std::acos(std::clamp((r21 * b1[m]).dot(b2[m]), -1.0, 1.0)));
      }
      if (Median(residual) < config.init_min_parallax_deg * kDegToRad) return replace_ref();
    }
    vo::BundleAdjust(fx, fy, config.huber_px, 20, &ba);
    Eigen::Isometry3d cam2_from_cam1 = ba.cam_from_world[1];
    const double baseline = cam2_from_cam1.translation().norm();
    if (!(baseline > 1e-9)) return replace_ref();
    // Metric scale: median ratio of measured to triangulated depth.
    double scale = 1.0 / baseline;
    std::vector<double> ratios;
    for (size_t p = 0; p < kept.size(); ++p) {
      const double d = DepthAt(init_ref.depth, init_ref.features.keypoints[kept[p].first]);
      const double z = ba.points_in_world[p].z();
      if (d > 0 && z > 0) ratios.push_back(d / z);
    }
    bool ref_depth = true;
    if (static_cast<int>(ratios.size()) < config.min_scale_samples) {
      ratios.clear();
      ref_depth = false;
      for (size_t p = 0; p < kept.size(); ++p) {
        const double d = DepthAt(cur.depth, cur.features.keypoints[kept[p].second]);
        const double z = (cam2_from_cam1 * ba.points_in_world[p]).z();
        if (d > 0 && z > 0) ratios.push_back(d / z);
      }
    }
    std::vector<double> z1;
    for (const auto& x : ba.points_in_world) z1.push_back(x.z());
    if (static_cast<int>(ratios.size()) >= config.min_scale_samples) {
      scale = Median(ratios);
      if (!has_map)
        scale_source = ref_depth ? "depth of the first keyframe" : "sparse metric depth";
    } else if (has_carry && carry_median_depth > 0) {
      scale = carry_median_depth / std::max(1e-9, Median(z1));  // carry the old segment's scale
    } else if (!has_map) {
      scale_source = "unit scale (none given)";
    }
    if (!std::isfinite(scale) || scale <= 0) return replace_ref();
    ba.cam_from_world[1].translation() *= scale;
    for (Eigen::Vector3d& x : ba.points_in_world) x *= scale;
    // A short baseline trades rotation against translation; the measured depth
    // does not: polish the pair again with it as a prior.
    if (config.depth_prior_sigma > 0 && !ratios.empty()) {
      ba.depth_prior_sigma = config.depth_prior_sigma;
      for (size_t p = 0; p < kept.size(); ++p) {
        const double d1 = DepthAt(init_ref.depth, init_ref.features.keypoints[kept[p].first]);
        const double d2 = DepthAt(cur.depth, cur.features.keypoints[kept[p].second]);
        const Eigen::Vector3d& x = ba.points_in_world[p];
        if (DepthAgrees(d1, x.z())) ba.depth_priors.push_back({0, static_cast<int>(p), d1});
        if (DepthAgrees(d2, (ba.cam_from_world[1] * x).z()))
          ba.depth_priors.push_back({1, static_cast<int>(p), d2});
      }
      vo::BundleAdjust(fx, fy, config.huber_px, 20, &ba);
    }
    cam2_from_cam1 = ba.cam_from_world[1];
    // The new segment's world frame: the first segment's first camera, or the
    // last tracked pose of the previous segment.
    const Eigen::Isometry3d world_from_cam1 =
        has_carry ? carry_world_from_cam : Eigen::Isometry3d::Identity();
    ++segment;
    init_ref.cam_from_world = world_from_cam1.inverse();
    cur.cam_from_world = cam2_from_cam1 * init_ref.cam_from_world;
    init_ref.landmark_of.assign(init_ref.features.size(), -1);
    cur.landmark_of.assign(cur.features.size(), -1);
    const int kf1 = static_cast<int>(keyframes.size());
    const int kf2 = kf1 + 1;
    for (size_t p = 0; p < kept.size(); ++p) {
      Landmark l;
      l.point_in_world = world_from_cam1 * ba.points_in_world[p];
      l.descriptor = cur.features.descriptors.row(kept[p].second).clone();
      l.observations = {{kf1, kept[p].first}, {kf2, kept[p].second}};
      l.created_kf = kf1;
      l.segment = segment;
      l.visible = l.found = 1;
      const int64_t id = next_landmark_id++;
      landmarks.emplace(id, std::move(l));
      init_ref.landmark_of[kept[p].first] = id;
      cur.landmark_of[kept[p].second] = id;
    }
    const int n_frames = std::max(1, cur.index - init_ref.index);
    // Per-frame velocity: the pair's motion spread evenly over the frames between.
    const Eigen::AngleAxisd aa(cam2_from_cam1.rotation());
    velocity = Eigen::Isometry3d::Identity();
    velocity.linear() = Eigen::AngleAxisd(aa.angle() / n_frames, aa.axis()).toRotationMatrix();
    velocity.translation() = cam2_from_cam1.translation() / n_frames;
    has_velocity = true;
    cur.rgb = cur.rgb.clone();
    cur.depth = cur.depth.clone();
    const int ref_frame_index = init_ref.index;
    AddKeyframe(std::move(init_ref), static_cast<int>(kept.size()));
    has_init_ref = false;
    const int id2 = AddKeyframe(cur, static_cast<int>(kept.size()));
    (void)id2;
    PoseRecord r0;
    r0.timestamp = keyframes[kf1].frame.timestamp;
    r0.ref_kf = kf1;
    poses.push_back(r0);
    (void)ref_frame_index;
    has_map = true;
    has_carry = false;
    result->num_inliers = static_cast<int>(kept.size());
    result->is_keyframe = true;
    result->stages.pose_ms += MsSince(t1);
    if (callback) {
      callback(PublicKeyframe(keyframes[kf1]));
      callback(PublicKeyframe(keyframes[kf2]));
    }
    last = cur;
    RecordPose(cur, kf2);
    BackfillPending(kf1, kf2);
    return TrackStatus::kReinitialized;
  }

  // Frames that went by without a pose while the map was being (re)initialised:
  // localise them against the new map (projection from a constant-velocity
  // guess, P3P RANSAC, refinement). Those that fail stay without a pose.
  void BackfillPending(int kf1, int kf2) {
    const Frame& ref = keyframes[kf1].frame;
    const Frame& second = keyframes[kf2].frame;
    const std::vector<int64_t> ids = LocalLandmarks(nullptr, 2);
    for (PendingFrame& p : pending) {
      if (p.index == ref.index || p.index >= second.index) continue;
      Frame f;
      f.index = p.index;
      f.timestamp = p.timestamp;
      f.features = std::move(p.features);
      f.landmark_of.assign(f.features.size(), -1);
      Eigen::Isometry3d guess = ref.cam_from_world;
      for (int k = ref.index; k < f.index; ++k) guess = velocity * guess;
      std::vector<int64_t> match =
          SearchByProjection(f, guess, ids, config.search_radius_lost_px, false);
      Eigen::Isometry3d pose = guess;
      if (PoseFromMatches(f, &match, true, &pose) < config.min_tracked_inliers) continue;
      f.cam_from_world = pose;
      RecordPose(f, f.index < ref.index ? kf1 : kf2);
      ++stats.backfilled;
    }
    pending.clear();
  }

  // ---------------------------------------------------------------- tracking
  // Landmarks of the recent keyframes of this segment plus those of the last frame.
  std::vector<int64_t> LocalLandmarks(const Frame* extra, int num_kfs) {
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
    for (int kf : SegmentKeyframes(num_kfs)) {
      for (int64_t id : keyframes[kf].frame.landmark_of) add(id);
    }
    return ids;
  }

  // Projection-guided matching: per landmark, the best keypoint within `radius`.
  // Returns per keypoint the matched landmark (-1 none).
  std::vector<int64_t> SearchByProjection(const Frame& cur, const Eigen::Isometry3d& cam_from_world,
                                          const std::vector<int64_t>& ids, double radius,
                                          bool count_visible) {
    const size_t n = cur.features.size();
    std::vector<int64_t> match(n, -1);
    std::vector<int> match_dist(n, 1 << 20);
    std::vector<int> cand;
    const Eigen::Vector4d& b = extractor.bounds();
    for (int64_t id : ids) {
      Landmark& l = landmarks.at(id);
      const Eigen::Vector3d p = cam_from_world * l.point_in_world;
      if (!(p.z() > 1e-3)) continue;
      const Eigen::Vector2d px(fx * p.x() / p.z() + camera.cx(), fy * p.y() / p.z() + camera.cy());
      if (px.x() < b[0] || px.y() < b[1] || px.x() > b[2] || px.y() > b[3]) continue;
      if (count_visible) ++l.visible;
      cur.features.InRadius(px, radius, &cand);
      BestTwoMatches m;
      for (int k : cand) m.Offer(vo::Hamming(l.descriptor, 0, cur.features.descriptors, k), k);
      if (!m.Accepted(config.max_hamming, config.ratio_test)) continue;
      if (m.best < match_dist[m.index]) {
        match_dist[m.index] = m.best;
        match[m.index] = id;
      }
    }
    return match;
  }

  // RANSAC P3P + motion-only refinement on the matches; keeps the inliers in
  // `match`. Returns the inlier count.
  // use_ransac false: *cam_from_world is the starting point; with
  // from_prediction its matches may hold gross outliers (a wide search window).
  int PoseFromMatches(const Frame& cur, std::vector<int64_t>* match, bool use_ransac,
                      Eigen::Isometry3d* cam_from_world, bool from_prediction = false,
                      int rounds = 2) {
    std::vector<int> kp;
    std::vector<Eigen::Vector3d> bearings, points;
    for (size_t i = 0; i < match->size(); ++i) {
      if ((*match)[i] < 0) continue;
      kp.push_back(static_cast<int>(i));
      bearings.push_back(cur.features.bearings[i]);
      points.push_back(landmarks.at((*match)[i]).point_in_world);
    }
    if (static_cast<int>(kp.size()) < config.min_tracked_inliers) return 0;
    std::vector<char> inl(kp.size(), 1);
    if (use_ransac) {
      const vo::AbsolutePoseResult abs = vo::EstimateAbsolutePose(bearings, points, ransac);
      if (!abs.success || abs.num_inliers < config.min_tracked_inliers) return 0;
      *cam_from_world = abs.cam_from_world;
      inl = abs.inliers;
    }
    const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
    const double ransac_err2 = config.ransac_threshold_px * config.ransac_threshold_px;
    int count = 0;
    // Without RANSAC the first round sees the outliers too: one more round,
    // the first one keeping only RANSAC-tight inliers.
    const int first_round = from_prediction ? 0 : 1;
    for (int round = first_round; round < 1 + rounds; ++round) {
      std::vector<Eigen::Vector3d> p_in;
      std::vector<Eigen::Vector2d> n_in;
      std::vector<double> w_in;
      for (size_t k = 0; k < kp.size(); ++k) {
        if (!inl[k]) continue;
        p_in.push_back(points[k]);
        n_in.push_back(cur.features.normalized[kp[k]]);
        w_in.push_back(cur.features.weight[kp[k]]);
      }
      if (static_cast<int>(p_in.size()) < config.min_tracked_inliers) return 0;
      vo::RefinePose(p_in, n_in, fx, fy, config.huber_px, config.motion_refine_iterations,
                     cam_from_world, w_in);
      count = 0;
      for (size_t k = 0; k < kp.size(); ++k) {
        inl[k] = ErrorSq(cur, kp[k], *cam_from_world, points[k]) <=
                 (round == 0 ? ransac_err2 : max_err2);
        count += inl[k];
      }
    }
    for (size_t k = 0; k < kp.size(); ++k) {
      if (!inl[k]) (*match)[kp[k]] = -1;
    }
    return count;
  }

  // Full tracking of `cur` from an initial pose guess; true on success.
  bool TrackWithGuess(Frame& cur, const Eigen::Isometry3d& guess, double radius, bool trust_guess,
                      TrackResult* result) {
    auto t0 = Clock::now();
    const std::vector<int64_t> ids =
        LocalLandmarks(last_tracked ? &last : nullptr, config.ba_window);
    std::vector<int64_t> match = SearchByProjection(cur, guess, ids, radius, false);
    result->stages.matching_ms += MsSince(t0);
    auto t1 = Clock::now();
    Eigen::Isometry3d pose = guess;
    int n = 0;
    if (trust_guess) {
      // A good prediction needs no hypotheses: refine it directly and accept it
      // when it explains most matches; otherwise fall back to P3P RANSAC.
      std::vector<int64_t> refined_match = match;
      n = PoseFromMatches(cur, &refined_match, false, &pose, /*from_prediction=*/true);
      const int matched = static_cast<int>(
          std::count_if(match.begin(), match.end(), [](int64_t id) { return id >= 0; }));
      if (n >= 2 * config.min_tracked_inliers && n >= config.guess_min_inlier_ratio * matched) {
        match.swap(refined_match);
      } else {
        n = 0;
        pose = guess;
      }
    }
    // One refinement is enough here: the second pass below polishes the pose.
    if (n == 0) n = PoseFromMatches(cur, &match, true, &pose, false, /*rounds=*/1);
    result->stages.pose_ms += MsSince(t1);
    if (n < config.min_tracked_inliers) return false;
    // Second pass: re-project the local map with the refined pose, tight window.
    t0 = Clock::now();
    std::vector<int64_t> match2 = SearchByProjection(
        cur, pose, ids, std::max(2.0 * config.max_reprojection_error_px, 4.0), true);
    result->stages.matching_ms += MsSince(t0);
    t1 = Clock::now();
    Eigen::Isometry3d pose2 = pose;
    const int n2 = PoseFromMatches(cur, &match2, false, &pose2);
    result->stages.pose_ms += MsSince(t1);
    if (n2 >= n) {
      pose = pose2;
      match = match2;
      n = n2;
    }
    cur.cam_from_world = pose;
    cur.landmark_of = match;
    for (int64_t id : match) {
      if (id >= 0) ++landmarks.at(id).found;
    }
    result->num_inliers = n;
    return true;
  }

  // Brute-force matching against recent keyframes (no prediction).
  bool Relocalize(Frame& cur, TrackResult* result) {
    for (int kf : SegmentKeyframes(config.reloc_keyframes)) {
      const auto t0 = Clock::now();
      const Frame& k = keyframes[kf].frame;
      std::vector<int> idx;
      for (size_t i = 0; i < k.landmark_of.size(); ++i) {
        if (k.landmark_of[i] >= 0 && landmarks.count(k.landmark_of[i]))
          idx.push_back(static_cast<int>(i));
      }
      if (static_cast<int>(idx.size()) < config.min_tracked_inliers) continue;
      const auto m = vo::MatchDescriptors(k.features.descriptors, idx, cur.features.descriptors, {},
                                          config.max_hamming, config.ratio_test, false);
      result->stages.matching_ms += MsSince(t0);
      std::vector<int64_t> match(cur.features.size(), -1);
      for (const auto& [i, j] : m) match[j] = k.landmark_of[i];
      const auto t1 = Clock::now();
      Eigen::Isometry3d pose = k.cam_from_world;
      const int n = PoseFromMatches(cur, &match, true, &pose);
      result->stages.pose_ms += MsSince(t1);
      if (n < config.min_tracked_inliers) continue;
      last_tracked = false;
      if (TrackWithGuess(cur, pose, config.search_radius_px, true, result)) return true;
    }
    return false;
  }

  // ---------------------------------------------------------------- mapping
  bool NeedKeyframe(const Frame& cur, int inliers) const {
    const KeyframeData& lk = keyframes.back();
    const int since = cur.index - lk.frame.index;
    if (since >= config.kf_max_interval) return true;
    // Weak tracking: a keyframe now, before the map runs out.
    if (inliers < 2 * config.min_tracked_inliers) return since >= 1;
    if (since < config.kf_min_interval) return false;
    if (inliers < config.kf_min_tracked_ratio * lk.tracked) return true;
    const double moved = (cur.cam_from_world.inverse().translation() -
                          lk.frame.cam_from_world.inverse().translation())
                             .norm();
    const double depth = MedianSceneDepth(cur);
    return depth > 0 && moved > config.kf_min_translation_ratio * depth;
  }

  // Matches unassociated keypoints a of f to b of g near their epipolar lines
  // (repetitive textures defeat a global ratio test); one-to-one, best distance wins.
  std::vector<std::pair<int, int>> EpipolarMatches(const Frame& f, const Frame& g,
                                                   const std::vector<int>& a,
                                                   const std::vector<int>& b) const {
    const Eigen::Isometry3d g_from_f = g.cam_from_world * f.cam_from_world.inverse();
    const Eigen::Vector3d t = g_from_f.translation();
    Eigen::Matrix3d tx;
    tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
    const Eigen::Matrix3d e = tx * g_from_f.rotation();
    const double max_dist =
        2.0 * config.ransac_threshold_px / (0.5 * (fx + fy));  // normalised units
    std::vector<int> best_for_b(g.features.size(), 1 << 20);
    std::vector<std::pair<int, int>> candidates;  // (i, j)
    std::vector<int> cand_dist;
    for (int i : a) {
      const Eigen::Vector2d& nf = f.features.normalized[i];
      const Eigen::Vector3d l = e * Eigen::Vector3d(nf.x(), nf.y(), 1.0);
      const double norm = std::hypot(l.x(), l.y());
      if (!(norm > 1e-12)) continue;
      BestTwoMatches m;
      for (int j : b) {
        const Eigen::Vector2d& ng = g.features.normalized[j];
        if (std::abs(l.x() * ng.x() + l.y() * ng.y() + l.z()) > max_dist * norm) continue;
        m.Offer(vo::Hamming(f.features.descriptors, i, g.features.descriptors, j), j);
      }
      if (!m.Accepted(config.max_hamming, config.ratio_test)) continue;
      candidates.push_back({i, m.index});
      cand_dist.push_back(m.best);
      best_for_b[m.index] = std::min(best_for_b[m.index], m.best);
    }
    std::vector<std::pair<int, int>> out;
    std::vector<char> used(g.features.size(), 0);
    for (size_t k = 0; k < candidates.size(); ++k) {
      const int j = candidates[k].second;
      if (cand_dist[k] != best_for_b[j] || used[j]) continue;
      used[j] = 1;
      out.push_back(candidates[k]);
    }
    return out;
  }

  void InsertKeyframe(Frame& cur, int inliers, TrackResult* result) {
    const auto t0 = Clock::now();
    cur.rgb = cur.rgb.clone();
    cur.depth = cur.depth.clone();
    const std::vector<int> neighbours = SegmentKeyframes(3);
    const int id = AddKeyframe(cur, inliers);
    Frame& f = keyframes[id].frame;
    for (size_t i = 0; i < f.landmark_of.size(); ++i) {
      if (f.landmark_of[i] < 0) continue;
      Landmark& l = landmarks.at(f.landmark_of[i]);
      l.observations.push_back({id, static_cast<int>(i)});
      l.descriptor =
          f.features.descriptors.row(static_cast<int>(i)).clone();  // follow appearance drift
    }
    // New landmarks from unmatched keypoints against neighbouring keyframes.
    const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
    for (int nb : neighbours) {
      Frame& g = keyframes[nb].frame;
      std::vector<int> a, b;
      for (size_t i = 0; i < f.landmark_of.size(); ++i)
        if (f.landmark_of[i] < 0) a.push_back(static_cast<int>(i));
      for (size_t i = 0; i < g.landmark_of.size(); ++i)
        if (g.landmark_of[i] < 0) b.push_back(static_cast<int>(i));
      if (a.empty() || b.empty()) continue;
      const auto m = EpipolarMatches(f, g, a, b);
      for (const auto& [i, j] : m) {
        Eigen::Vector3d x;
        if (!vo::Triangulate(f.cam_from_world, g.cam_from_world, f.features.normalized[i],
                             g.features.normalized[j], &x))
          continue;
        if ((f.cam_from_world * x).z() <= 0 || (g.cam_from_world * x).z() <= 0) continue;
        if (vo::ParallaxAngle(f.cam_from_world, g.cam_from_world, x) <
            config.min_triangulation_angle_deg * kDegToRad)
          continue;
        if (ErrorSq(f, i, f.cam_from_world, x) > max_err2 ||
            ErrorSq(g, j, g.cam_from_world, x) > max_err2)
          continue;
        Landmark l;
        l.point_in_world = x;
        l.descriptor = f.features.descriptors.row(i).clone();
        l.observations = {{nb, j}, {id, i}};
        l.created_kf = id;
        l.segment = segment;
        l.visible = l.found = 1;
        const int64_t lid = next_landmark_id++;
        landmarks.emplace(lid, std::move(l));
        f.landmark_of[i] = lid;
        g.landmark_of[j] = lid;
      }
    }
    // Culling: landmarks rarely found where they should be visible, or seen by too few keyframes.
    std::vector<int64_t> dead;
    for (auto& [lid, l] : landmarks) {
      if (l.segment != segment) continue;
      const int age = id - l.created_kf;
      if (age < config.cull_after_keyframes) continue;
      if (static_cast<int>(l.observations.size()) < config.min_landmark_observations ||
          (l.visible >= 8 && l.found < 0.25 * l.visible)) {
        dead.push_back(lid);
      }
    }
    for (int64_t lid : dead) RemoveLandmark(lid);
    result->stages.mapping_ms += MsSince(t0);
    result->is_keyframe = true;
    cur.landmark_of = f.landmark_of;
    if (config.local_ba) {
      const auto t1 = Clock::now();
      StartLocalBa();
      if (!config.ba_thread) ApplyBa(ba_future.get());
      result->stages.ba_ms += MsSince(t1);
      cur.cam_from_world = f.cam_from_world;
    }
    if (callback) callback(PublicKeyframe(keyframes[id]));
  }

  // Measured depth priors of the observations of camera `c` (a keyframe with metric depth).
  // A keypoint on a depth edge reads the depth of the other surface: such
  // measurements disagree with the map by far more than its scale error.
  static bool DepthAgrees(double measured, double estimated) {
    return measured > 0 && std::abs(estimated - measured) < 0.15 * measured;
  }

  void AddDepthPriors(const Frame& f, int c, const std::vector<std::pair<int, int>>& kp_point,
                      vo::BaProblem* problem) const {
    if (f.depth.empty() || config.depth_prior_sigma <= 0) return;
    for (const auto& [kp, point] : kp_point) {
      const double d = DepthAt(f.depth, f.features.keypoints[kp]);
      const double z = (problem->cam_from_world[c] * problem->points_in_world[point]).z();
      if (DepthAgrees(d, z)) problem->depth_priors.push_back({c, point, d});
    }
  }

  // The window: the newest ba_window keyframes of the segment, the oldest
  // ba_fixed of them held fixed (gauge). Older keyframes that observe the
  // window's landmarks join as fixed cameras: their observations keep the
  // window's scale tied to the map instead of letting it float. Keyframes with
  // measured depth add depth priors.
  void StartLocalBa() {
    WaitBa();  // one BA at a time; never drop a finished one
    BaJob job;
    const std::vector<int> window = SegmentKeyframes(config.ba_window);  // newest first
    if (window.size() < 2) return;
    std::unordered_map<int, int> cam_index;
    const int num_fixed = std::min<int>(config.ba_fixed, static_cast<int>(window.size()) - 1);
    for (size_t w = 0; w < window.size(); ++w) {
      cam_index[window[w]] = static_cast<int>(w);
      job.kf_ids.push_back(window[w]);
      job.problem.cam_from_world.push_back(keyframes[window[w]].frame.cam_from_world);
      job.problem.camera_fixed.push_back(static_cast<int>(w) >=
                                         static_cast<int>(window.size()) - num_fixed);
    }
    std::unordered_map<int64_t, int> point_index;
    std::vector<std::vector<std::pair<int, int>>> cam_obs(window.size());  // (keypoint, point)
    for (size_t w = 0; w < window.size(); ++w) {
      const Frame& f = keyframes[window[w]].frame;
      for (size_t i = 0; i < f.landmark_of.size(); ++i) {
        const int64_t lid = f.landmark_of[i];
        if (lid < 0 || !landmarks.count(lid)) continue;
        auto [it, inserted] = point_index.emplace(lid, static_cast<int>(job.landmark_ids.size()));
        if (inserted) {
          job.landmark_ids.push_back(lid);
          job.problem.points_in_world.push_back(landmarks.at(lid).point_in_world);
        }
        job.problem.observations.push_back(
            {static_cast<int>(w), it->second, f.features.normalized[i], f.features.weight[i]});
        cam_obs[w].push_back({static_cast<int>(i), it->second});
      }
    }
    // Fixed observers: the newest older keyframes seeing the window's landmarks.
    std::vector<std::pair<int, std::pair<int, int>>> outside;  // (kf, (keypoint, point))
    for (size_t p = 0; p < job.landmark_ids.size(); ++p) {
      for (const auto& [kf, kp] : landmarks.at(job.landmark_ids[p]).observations) {
        if (cam_index.count(kf) || keyframes[kf].segment != segment) continue;
        if (keyframes[kf].frame.landmark_of[kp] != job.landmark_ids[p]) continue;
        outside.push_back({kf, {kp, static_cast<int>(p)}});
      }
    }
    std::sort(outside.begin(), outside.end(),
              [](const auto& a, const auto& b) { return a.first > b.first; });
    for (const auto& [kf, obs] : outside) {
      auto it = cam_index.find(kf);
      if (it == cam_index.end()) {
        if (static_cast<int>(cam_index.size() - window.size()) >= config.ba_max_observers) continue;
        it = cam_index.emplace(kf, static_cast<int>(job.kf_ids.size())).first;
        job.kf_ids.push_back(kf);
        job.problem.cam_from_world.push_back(keyframes[kf].frame.cam_from_world);
        job.problem.camera_fixed.push_back(1);
        cam_obs.emplace_back();
      }
      const vo::Features& kf_features = keyframes[kf].frame.features;
      job.problem.observations.push_back({it->second, obs.second, kf_features.normalized[obs.first],
                                          kf_features.weight[obs.first]});
      cam_obs[it->second].push_back(obs);
    }
    job.problem.depth_prior_sigma = config.depth_prior_sigma;
    for (size_t c = 0; c < job.kf_ids.size(); ++c) {
      AddDepthPriors(keyframes[job.kf_ids[c]].frame, static_cast<int>(c), cam_obs[c], &job.problem);
    }
    const double fxx = fx, fyy = fy, huber = config.huber_px;
    const int iters = config.ba_iterations;
    const bool async = config.ba_thread;
    ba_future = std::async(async ? std::launch::async : std::launch::deferred,
                           [job = std::move(job), fxx, fyy, huber, iters]() mutable {
                             const auto t0 = Clock::now();
                             vo::BundleAdjust(fxx, fyy, huber, iters, &job.problem);
                             job.ms = MsSince(t0);
                             return job;
                           });
  }

  void ApplyBa(BaJob job) {
    for (size_t c = 0; c < job.kf_ids.size(); ++c) {
      if (!job.problem.camera_fixed[c])
        keyframes[job.kf_ids[c]].frame.cam_from_world = job.problem.cam_from_world[c];
    }
    const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
    for (size_t p = 0; p < job.landmark_ids.size(); ++p) {
      auto it = landmarks.find(job.landmark_ids[p]);
      if (it == landmarks.end()) continue;
      Landmark& l = it->second;
      l.point_in_world = job.problem.points_in_world[p];
      // Drop observations the adjusted point no longer explains.
      std::vector<std::pair<int, int>> keep;
      for (const auto& [kf, kp] : l.observations) {
        const Frame& f = keyframes[kf].frame;
        if (ErrorSq(f, kp, f.cam_from_world, l.point_in_world) <= max_err2) {
          keep.push_back({kf, kp});
        } else if (keyframes[kf].frame.landmark_of[kp] == job.landmark_ids[p]) {
          keyframes[kf].frame.landmark_of[kp] = -1;
        }
      }
      l.observations = keep;
      if (l.observations.size() < 2) RemoveLandmark(job.landmark_ids[p]);
    }
    t_ba.push_back(job.ms);
  }

  void PollBa() {
    if (ba_future.valid() &&
        ba_future.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      ApplyBa(ba_future.get());
    }
  }

  void WaitBa() {
    if (ba_future.valid()) ApplyBa(ba_future.get());
  }

  // ---------------------------------------------------------------- per frame
  TrackResult Track(const cv::Mat& image, double timestamp, const cv::Mat& metric_depth) {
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
    cur.features = extractor.Extract(gray);
    cur.landmark_of.assign(cur.features.size(), -1);
    result.num_features = static_cast<int>(cur.features.size());
    result.stages.features_ms = MsSince(t0);

    TrackStatus status;
    if (!has_map || has_carry) {
      PendingFrame pending_frame{cur.index, cur.timestamp,
                                 cur.features};  // TryInitialize may take cur
      status = NoPoseStatus();
      // A lost segment still tries its old map first.
      if (has_map && Relocalize(cur, &result)) {
        status = TrackStatus::kOk;
        has_carry = false;
        has_init_ref = false;
        ++stats.relocalizations;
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
        ++stats.reinitializations;
        last_tracked = true;
        consecutive_lost = 0;
      }
    } else {
      bool ok = false;
      if (last_tracked) {
        const Eigen::Isometry3d guess =
            has_velocity ? velocity * last.cam_from_world : last.cam_from_world;
        ok = TrackWithGuess(cur, guess, config.search_radius_px, config.guess_min_inlier_ratio < 1,
                            &result);
        if (!ok)
          ok = TrackWithGuess(cur, last.cam_from_world, config.search_radius_lost_px, false,
                              &result);
      }
      if (!ok) {
        ok = Relocalize(cur, &result);
        if (ok) ++stats.relocalizations;
      }
      status = ok ? TrackStatus::kOk : TrackStatus::kLost;
    }

    if (status == TrackStatus::kOk) {
      if (last_tracked && cur.index == last.index + 1) {
        velocity = cur.cam_from_world * last.cam_from_world.inverse();
        has_velocity = true;
      } else {
        has_velocity = false;
      }
      if (NeedKeyframe(cur, result.num_inliers)) InsertKeyframe(cur, result.num_inliers, &result);
      RecordPose(cur, static_cast<int>(keyframes.size()) - 1);
      last = std::move(cur);
      last_tracked = true;
      consecutive_lost = 0;
    } else if (status == TrackStatus::kLost) {
      result.num_inliers = 0;
      ++consecutive_lost;
      if (last_tracked) {
        carry_world_from_cam = last.cam_from_world.inverse();
        carry_median_depth = MedianSceneDepth(last);
      }
      last_tracked = false;
      has_velocity = false;
      if (consecutive_lost >= config.max_lost_before_reinit && !has_carry) {
        has_carry = true;  // start a new segment anchored at the last tracked pose
        has_init_ref = false;
      }
    }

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
};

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
  for (const KeyframeData& k : impl_->keyframes) out.push_back(impl_->PublicKeyframe(k));
  return out;
}

Trajectory VisualOdometry::TrajectoryEstimate() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  const_cast<Impl*>(impl_.get())->WaitBa();
  Trajectory t;
  for (const PoseRecord& r : impl_->poses) {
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

std::string VisualOdometry::ScaleSource() const {
  std::lock_guard<std::recursive_mutex> lock(impl_->mutex);
  return impl_->scale_source;
}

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
