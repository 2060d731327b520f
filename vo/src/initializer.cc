// The first map of a segment: two views with enough parallax (five-point, or P3P
// when the first view has measured depth), triangulated and scaled.
#include "visual_odometry_impl.h"

#include <algorithm>
#include <cmath>

#include "s2d/core/error.h"

namespace s2d {

using vo::Clock;
using vo::kDegToRad;
using vo::Median;
using vo::MsSince;

TrackStatus VisualOdometry::Impl::NoPoseStatus() const {
  return has_map ? TrackStatus::kLost : TrackStatus::kInitializing;
}

int VisualOdometry::Impl::CountDepthSamples(const Frame& f) const {
  if (f.depth.empty()) return 0;
  int n = 0;
  for (const cv::KeyPoint& kp : f.features.keypoints) n += DepthAt(f.depth, kp) > 0;
  return n;
}

vo::RelativePoseResult VisualOdometry::Impl::RelativePoseFromDepth(const std::vector<std::pair<int, int>>& matches,
                                             const std::vector<Eigen::Vector3d>& b1,
                                             const std::vector<Eigen::Vector3d>& b2,
                                             const Frame& cur) const {
  vo::RelativePoseResult out;
  out.inliers.assign(matches.size(), 0);
  std::vector<Eigen::Vector3d> bearings, points;
  std::vector<size_t> which;
  for (size_t m = 0; m < matches.size(); ++m) {
    const int i = matches[m].first;
    const double d = DepthAt(init_ref->depth, init_ref->features.keypoints[i]);
    if (d <= 0) continue;
    const Eigen::Vector2d& n = init_ref->features.normalized[i];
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

// Depth at a keypoint when its window agrees: a keypoint on a depth edge, or
// one whose depth pixel sees the other surface through a colour/depth
// misregistration, would start the map with a wrong point. Holes are allowed
// (structured-light sensors leave a grid of them): a quarter of the window
// must hold depth, and the keypoint takes the median of it.
double VisualOdometry::Impl::StableDepthAt(const cv::Mat& depth, const cv::KeyPoint& kp) const {
  const int r = config.init_depth_window_px;
  const int x0 = static_cast<int>(std::lround(kp.pt.x)), y0 = static_cast<int>(std::lround(kp.pt.y));
  if (x0 - r < 0 || y0 - r < 0 || x0 + r >= depth.cols || y0 + r >= depth.rows) return 0;
  std::vector<float> valid;
  valid.reserve((2 * r + 1) * (2 * r + 1));
  for (int y = y0 - r; y <= y0 + r; ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = x0 - r; x <= x0 + r; ++x) {
      const float v = row[x];
      if (std::isfinite(v) && v >= config.min_depth_m && v <= config.max_depth_m) valid.push_back(v);
    }
  }
  if (valid.empty() || 4 * valid.size() < static_cast<size_t>((2 * r + 1) * (2 * r + 1))) return 0;
  const auto [lo, hi] = std::minmax_element(valid.begin(), valid.end());
  if (*hi > (1 + config.init_depth_max_step) * *lo) return 0;
  std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  return valid[valid.size() / 2];
}

// With measured depth the map needs no second view: every keypoint with a
// stable depth becomes a landmark, in the sensor's metric scale, and tracking
// starts at the next frame.
bool VisualOdometry::Impl::InitializeFromDepth(Frame& cur, TrackResult* result) {
  if (!config.init_from_depth || cur.depth.empty()) return false;
  const auto t0 = Clock::now();
  std::vector<std::pair<int, double>> seeds;  // (keypoint, depth)
  for (size_t i = 0; i < cur.features.size(); ++i) {
    const double d = StableDepthAt(cur.depth, cur.features.keypoints[i]);
    if (d > 0) seeds.push_back({static_cast<int>(i), d});
  }
  if (static_cast<int>(seeds.size()) < config.init_min_landmarks) return false;
  const Eigen::Isometry3d world_from_cam =
      has_carry ? carry_world_from_cam : Eigen::Isometry3d::Identity();
  ++segment;
  cur.cam_from_world = world_from_cam.inverse();
  cur.rgb = cur.rgb.clone();
  cur.depth = cur.depth.clone();
  cur.landmark_of.assign(cur.features.size(), -1);
  const int kf = static_cast<int>(keyframes.size());
  for (const auto& [i, d] : seeds) {
    const Eigen::Vector2d& n = cur.features.normalized[i];
    Landmark l;
    l.point_in_world = world_from_cam * (d * Eigen::Vector3d(n.x(), n.y(), 1.0));
    l.descriptor = cur.features.descriptors.row(i).clone();
    l.observations = {{kf, i}};
    l.created_kf = kf;
    l.segment = segment;
    l.depth_anchored = true;
    l.visible = l.found = 1;
    const int64_t id = next_landmark_id++;
    landmarks.emplace(id, std::move(l));
    cur.landmark_of[i] = id;
  }
  AddKeyframe(cur, static_cast<int>(seeds.size()));
  RecordPose(cur, kf);
  if (!has_map) map_scale = MapScale::kFirstKeyframeDepth;
  map_is_metric = true;
  has_map = true;
  has_carry = false;
  init_ref.reset();
  velocity.reset();
  pending.clear();
  result->num_inliers = static_cast<int>(seeds.size());
  result->is_keyframe = true;
  result->stages.pose_ms += MsSince(t0);
  if (callback) callback(PublicKeyframe(keyframes[kf]));
  last = cur;
  return true;
}

void VisualOdometry::Impl::SetInitRef(Frame&& f) {
  init_ref = std::move(f);
  init_ref->rgb = init_ref->rgb.clone();
  init_ref->depth = init_ref->depth.clone();  // the caller may reuse its buffers
}

TrackStatus VisualOdometry::Impl::TryInitialize(Frame& cur, TrackResult* result) {
  const auto t0 = Clock::now();
  if (static_cast<int>(cur.features.size()) < config.init_min_matches) {
    return NoPoseStatus();  // black / textureless: wait (keep the reference)
  }
  if (!init_ref) {
    SetInitRef(std::move(cur));
    return NoPoseStatus();
  }
  const int waited = cur.index - init_ref->index;
  // A reference with metric depth is the scale of the whole map: keep it
  // while it still matches, however long the parallax takes to come.
  const bool ref_has_depth = CountDepthSamples(*init_ref) >= config.min_scale_samples;
  auto replace_ref = [&]() {
    if (waited >= config.init_max_frames && !ref_has_depth) SetInitRef(std::move(cur));
    return NoPoseStatus();
  };
  const auto matches =
      vo::MatchDescriptors(init_ref->features.descriptors, {}, cur.features.descriptors, {},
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
    disp.push_back((init_ref->features.undistorted_px[i] - cur.features.undistorted_px[j]).norm());
    b1.push_back(init_ref->features.bearings[i]);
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
    if (!vo::Triangulate(cam1, cam2, init_ref->features.normalized[i], cur.features.normalized[j],
                         &x))
      continue;
    if (x.z() <= 0 || (cam2 * x).z() <= 0) continue;
    const double angle = vo::ParallaxAngle(cam1, cam2, x);
    parallax.push_back(angle);
    if (angle < config.min_triangulation_angle_deg * kDegToRad) continue;
    if (ErrorSq(*init_ref, i, cam1, x) > max_err2 || ErrorSq(cur, j, cam2, x) > max_err2) continue;
    const int p = static_cast<int>(ba.points_in_world.size());
    ba.points_in_world.push_back(x);
    ba.observations.push_back(
        {0, p, init_ref->features.normalized[i], init_ref->features.weight[i]});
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
    const double d = DepthAt(init_ref->depth, init_ref->features.keypoints[kept[p].first]);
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
      map_scale = ref_depth ? MapScale::kFirstKeyframeDepth : MapScale::kSparseMetricDepth;
    map_is_metric = true;
  } else if (has_carry && carry_median_depth > 0) {
    scale = carry_median_depth / std::max(1e-9, Median(z1));  // carry the old segment's scale
  } else if (!has_map) {
    map_scale = MapScale::kUnit;
  }
  if (!std::isfinite(scale) || scale <= 0) return replace_ref();
  ba.cam_from_world[1].translation() *= scale;
  for (Eigen::Vector3d& x : ba.points_in_world) x *= scale;
  // A short baseline trades rotation against translation; the measured depth
  // does not: polish the pair again with it as a prior.
  if (config.depth_prior_sigma > 0 && !ratios.empty()) {
    ba.depth_prior_sigma = config.depth_prior_sigma;
    for (size_t p = 0; p < kept.size(); ++p) {
      const double d1 = DepthAt(init_ref->depth, init_ref->features.keypoints[kept[p].first]);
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
  init_ref->cam_from_world = world_from_cam1.inverse();
  cur.cam_from_world = cam2_from_cam1 * init_ref->cam_from_world;
  init_ref->landmark_of.assign(init_ref->features.size(), -1);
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
    init_ref->landmark_of[kept[p].first] = id;
    cur.landmark_of[kept[p].second] = id;
  }
  const int n_frames = std::max(1, cur.index - init_ref->index);
  // Per-frame velocity: the pair's motion spread evenly over the frames between.
  velocity = vo::SplitMotion(cam2_from_cam1, n_frames);
  cur.rgb = cur.rgb.clone();
  cur.depth = cur.depth.clone();
  AddKeyframe(std::move(*init_ref), static_cast<int>(kept.size()));
  init_ref.reset();
  AddKeyframe(cur, static_cast<int>(kept.size()));
  PoseRecord r0;
  r0.timestamp = keyframes[kf1].frame.timestamp;
  r0.ref_kf = kf1;
  poses.push_back(r0);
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
void VisualOdometry::Impl::BackfillPending(int kf1, int kf2) {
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
    const Eigen::Isometry3d guess =
        vo::RepeatMotion(*velocity, std::max(0, f.index - ref.index)) * ref.cam_from_world;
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

}  // namespace s2d
