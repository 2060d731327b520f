// Per-frame tracking against the local map: projection-guided search, P3P
// RANSAC, motion-only refinement.
#include "visual_odometry_impl.h"

#include <algorithm>
#include <cmath>

#include <opencv2/video/tracking.hpp>

#include "s2d/core/error.h"

namespace s2d {

using vo::BestTwoMatches;
using vo::Clock;
using vo::kDegToRad;
using vo::Median;
using vo::MsSince;

// Projection-guided matching: per landmark, the best keypoint within `radius`.
// Returns per keypoint the matched landmark (-1 none).
std::vector<int64_t> VisualOdometry::Impl::SearchByProjection(const Frame& cur, const Eigen::Isometry3d& cam_from_world,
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
int VisualOdometry::Impl::PoseFromMatches(const Frame& cur, std::vector<int64_t>* match,
                                          bool use_ransac, Eigen::Isometry3d* cam_from_world,
                                          bool from_prediction, int rounds,
                                          const vo::RansacOptions* options, int min_inliers,
                                          const vo::CentrePrior* prior) {
  const int need = min_inliers > 0 ? min_inliers : config.min_tracked_inliers;
  std::vector<int> kp;
  std::vector<Eigen::Vector3d> bearings, points;
  std::vector<double> sigma;
  for (size_t i = 0; i < match->size(); ++i) {
    if ((*match)[i] < 0) continue;
    kp.push_back(static_cast<int>(i));
    bearings.push_back(cur.features.bearings[i]);
    points.push_back(landmarks.at((*match)[i]).point_in_world);
    sigma.push_back(1.0 / cur.features.weight[i]);
  }
  if (static_cast<int>(kp.size()) < need) return 0;
  std::vector<char> inl(kp.size(), 1);
  if (use_ransac) {
    const vo::AbsolutePoseResult abs =
        vo::EstimateAbsolutePose(bearings, points, options ? *options : ransac, sigma);
    if (!abs.success || abs.num_inliers < need) return 0;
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
    if (static_cast<int>(p_in.size()) < need) return 0;
    vo::RefinePose(p_in, n_in, fx, fy, config.huber_px, config.motion_refine_iterations,
                   cam_from_world, w_in, prior);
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
bool VisualOdometry::Impl::TrackWithGuess(Frame& cur, const Eigen::Isometry3d& guess, double radius,
                                          bool trust_guess, TrackResult* result,
                                          const vo::CentrePrior* prior,
                                          const std::vector<int>& also_keyframes) {
  auto t0 = Clock::now();
  const std::vector<int64_t> ids =
      LocalLandmarks(last_tracked ? &last : nullptr, config.ba_window, also_keyframes);
  std::vector<int64_t> match = SearchByProjection(cur, guess, ids, radius, false);
  result->stages.matching_ms += MsSince(t0);
  auto t1 = Clock::now();
  Eigen::Isometry3d pose = guess;
  int n = 0;
  if (trust_guess) {
    // A good prediction needs no hypotheses: refine it directly and accept it
    // when it explains most matches; otherwise fall back to P3P RANSAC.
    std::vector<int64_t> refined_match = match;
    n = PoseFromMatches(cur, &refined_match, false, &pose, /*from_prediction=*/true, 2, nullptr, 0,
                        prior);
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
  if (n == 0) n = PoseFromMatches(cur, &match, true, &pose, false, /*rounds=*/1, nullptr, 0, prior);
  if (n < config.min_tracked_inliers) {
    // Under blur the matches spread beyond the RANSAC threshold, and no
    // 4-point sample explains enough of them. A robust
    // refinement from the guess (the motion model, or a relocalisation
    // hypothesis) still finds the pose when most matches agree with it.
    pose = guess;
    n = PoseFromMatches(cur, &match, false, &pose, /*from_prediction=*/true, 2, nullptr, 0, prior);
  }
  result->stages.pose_ms += MsSince(t1);
  if (n < config.min_tracked_inliers) return false;
  // Second pass: re-project the local map with the refined pose, tight window.
  t0 = Clock::now();
  std::vector<int64_t> match2 = SearchByProjection(
      cur, pose, ids, std::max(2.0 * config.max_reprojection_error_px, 4.0), true);
  result->stages.matching_ms += MsSince(t0);
  t1 = Clock::now();
  Eigen::Isometry3d pose2 = pose;
  const int n2 = PoseFromMatches(cur, &match2, false, &pose2, false, 2, nullptr, 0, prior);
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

std::optional<vo::CentrePrior> VisualOdometry::Impl::MotionPrior(
    const Eigen::Isometry3d& predicted) const {
  if (!(config.motion_prior_depth_ratio > 0)) return std::nullopt;
  const double depth = MedianSceneDepth(last);
  if (!(depth > 0)) return std::nullopt;
  return vo::CentrePrior{predicted.inverse().translation(), config.motion_prior_depth_ratio * depth};
}

// Frame-to-frame optical flow of the last frame's map points: under motion blur
// ORB's corners and descriptors change from frame to frame, the image patches
// much less. The flow gives 2D-3D matches for P3P; projection matching around
// the flow pose then restores ORB associations where it can.
bool VisualOdometry::Impl::TrackWithFlow(Frame& cur, TrackResult* result, bool* flow_only) {
  *flow_only = false;
  if (!config.flow_fallback || !last_tracked || last.gray.empty()) return false;
  if (static_cast<int>(last.flow_px.size()) < config.min_tracked_inliers) return false;
  auto t0 = Clock::now();
  const cv::Size window(config.flow_window_px, config.flow_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
  std::vector<cv::Point2f> next, back;
  std::vector<uchar> ok_fwd, ok_bwd;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(last.gray, cur.gray, last.flow_px, next, ok_fwd, err, window,
                           config.flow_levels, criteria);
  cv::calcOpticalFlowPyrLK(cur.gray, last.gray, next, back, ok_bwd, err, window,
                           config.flow_levels, criteria);
  std::vector<cv::Point2f> px;
  std::vector<int64_t> ids;
  std::vector<Eigen::Vector3d> bearings, points;
  std::vector<Eigen::Vector2d> normalized;
  const Eigen::Vector4d& b = extractor.bounds();
  for (size_t k = 0; k < next.size(); ++k) {
    if (!ok_fwd[k] || !ok_bwd[k]) continue;
    const cv::Point2f d = back[k] - last.flow_px[k];
    if (d.dot(d) > config.flow_max_roundtrip_px * config.flow_max_roundtrip_px) continue;
    auto it = landmarks.find(last.flow_landmark[k]);
    if (it == landmarks.end()) continue;
    Eigen::Vector2d n((next[k].x - camera.cx()) / fx, (next[k].y - camera.cy()) / fy);
    if (camera.HasDistortion()) n = camera.Undistort(n);
    const double u = fx * n.x() + camera.cx(), v = fy * n.y() + camera.cy();
    if (u < b[0] || v < b[1] || u > b[2] || v > b[3]) continue;
    px.push_back(next[k]);
    ids.push_back(it->first);
    normalized.push_back(n);
    bearings.push_back(Eigen::Vector3d(n.x(), n.y(), 1.0).normalized());
    points.push_back(it->second.point_in_world);
  }
  result->stages.matching_ms += MsSince(t0);
  t0 = Clock::now();
  if (static_cast<int>(px.size()) < config.min_tracked_inliers) return false;
  const vo::AbsolutePoseResult abs = vo::EstimateAbsolutePose(bearings, points, ransac);
  if (!abs.success || abs.num_inliers < config.min_tracked_inliers) return false;
  Eigen::Isometry3d pose = abs.cam_from_world;
  std::vector<Eigen::Vector3d> p_in;
  std::vector<Eigen::Vector2d> n_in;
  for (size_t k = 0; k < px.size(); ++k) {
    if (!abs.inliers[k]) continue;
    p_in.push_back(points[k]);
    n_in.push_back(normalized[k]);
  }
  vo::RefinePose(p_in, n_in, fx, fy, config.huber_px, config.motion_refine_iterations, &pose);
  const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
  std::vector<cv::Point2f> kept_px;
  std::vector<int64_t> kept_ids;
  for (size_t k = 0; k < px.size(); ++k) {
    if (vo::ReprojectionErrorSq(pose, points[k], normalized[k], fx, fy) > max_err2) continue;
    kept_px.push_back(px[k]);
    kept_ids.push_back(ids[k]);
  }
  result->stages.pose_ms += MsSince(t0);
  if (static_cast<int>(kept_px.size()) < config.min_tracked_inliers) return false;
  if (TrackWithGuess(cur, pose, config.search_radius_px, true, result)) return true;
  // ORB found too little around the flow pose: the flow alone carries this frame.
  cur.cam_from_world = pose;
  cur.flow_px = std::move(kept_px);
  cur.flow_landmark = std::move(kept_ids);
  result->num_inliers = static_cast<int>(cur.flow_px.size());
  *flow_only = true;
  return true;
}

void VisualOdometry::Impl::SetFlowPoints(Frame& f) const {
  if (!f.flow_px.empty()) return;  // tracked by flow: its flow points are set
  for (size_t i = 0; i < f.landmark_of.size(); ++i) {
    if (f.landmark_of[i] < 0) continue;
    f.flow_px.push_back(f.features.keypoints[i].pt);
    f.flow_landmark.push_back(f.landmark_of[i]);
  }
}

}  // namespace s2d
