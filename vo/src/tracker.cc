// Per-frame tracking against the local map: projection-guided search, P3P
// RANSAC, motion-only refinement.
#include "visual_odometry_impl.h"

#include <algorithm>
#include <cmath>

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
int VisualOdometry::Impl::PoseFromMatches(const Frame& cur, std::vector<int64_t>* match, bool use_ransac,
                    Eigen::Isometry3d* cam_from_world, bool from_prediction,
                    int rounds) {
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
bool VisualOdometry::Impl::TrackWithGuess(Frame& cur, const Eigen::Isometry3d& guess, double radius, bool trust_guess,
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

}  // namespace s2d
