// Relocalisation of a frame whose tracking failed: against the recent
// keyframes first (a short loss: blur, a fast turn), then against the
// keyframes of the whole map that look most alike (the camera came back to a
// place it saw long ago, or was carried elsewhere); failing both, a bridge
// from the newest keyframe.
#include <algorithm>

#include "visual_odometry_impl.h"

namespace s2d {

using vo::Clock;
using vo::kDegToRad;
using vo::Median;
using vo::MsSince;

bool VisualOdometry::Impl::RelocalizeAgainst(int kf, const std::vector<std::pair<int, int>>& m,
                                             Frame& cur, TrackResult* result) {
  const Frame& k = keyframes[kf].frame;
  std::vector<int64_t> match(cur.features.size(), -1);
  for (const auto& [i, j] : m) match[j] = k.landmark_of[i];
  const auto t1 = Clock::now();
  Eigen::Isometry3d pose = k.cam_from_world;
  // A hypothesis needs fewer inliers than tracking: the guided search around
  // it (TrackWithGuess) must still reach min_tracked_inliers.
  const int n =
      PoseFromMatches(cur, &match, true, &pose, false, 2, &reloc_ransac, config.reloc_min_inliers);
  result->stages.pose_ms += MsSince(t1);
  if (n < config.reloc_min_inliers) return false;
  last_tracked = false;
  // The guided search must look at the map around the keyframe matched: after
  // a long loss that is not the newest keyframes' local map.
  std::vector<int> around = CovisibleKeyframes(kf, config.ba_window);
  around.push_back(kf);
  return TrackWithGuess(cur, pose, config.search_radius_px, true, result, nullptr, around);
}

bool VisualOdometry::Impl::Relocalize(Frame& cur, TrackResult* result) {
  const std::vector<int> recent = SegmentKeyframes(config.reloc_keyframes);
  for (int kf : recent) {
    const auto t0 = Clock::now();
    const Frame& k = keyframes[kf].frame;
    const std::vector<int> idx = MappedKeypoints(k);
    if (static_cast<int>(idx.size()) < config.reloc_min_inliers) continue;
    const auto m = vo::MatchDescriptors(k.features.descriptors, idx, cur.features.descriptors, {},
                                        config.max_hamming, config.ratio_test, false);
    result->stages.matching_ms += MsSince(t0);
    if (static_cast<int>(m.size()) < config.reloc_min_inliers) continue;
    if (RelocalizeAgainst(kf, m, cur, result)) return true;
  }
  // The whole map: the older keyframes most alike in appearance (PlaceIndex),
  // ranked by their descriptor matches; the best are tried. A long loss
  // tries it only on every reloc_global_every-th frame.
  if (consecutive_lost % config.reloc_global_every != 0) return false;
  const auto t0 = Clock::now();
  struct Candidate {
    int kf;
    std::vector<std::pair<int, int>> matches;
  };
  std::vector<Candidate> candidates;
  const auto alike =
      place_index.Query(cur.features.descriptors, 3 * config.reloc_keyframes, [&](int id) {
        return keyframes[id].segment == segment &&
               std::find(recent.begin(), recent.end(), id) == recent.end();
      });
  for (const auto& [kf, votes] : alike) {
    const Frame& k = keyframes[kf].frame;
    const std::vector<int> idx = MappedKeypoints(k);
    if (static_cast<int>(idx.size()) < config.reloc_min_inliers) continue;
    auto m = vo::MatchDescriptors(k.features.descriptors, idx, cur.features.descriptors, {},
                                  config.max_hamming, config.ratio_test, false);
    if (static_cast<int>(m.size()) >= config.reloc_min_inliers)
      candidates.push_back({kf, std::move(m)});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.matches.size() > b.matches.size();
  });
  result->stages.matching_ms += MsSince(t0);
  const size_t tries = std::min<size_t>(candidates.size(), config.reloc_keyframes);
  for (size_t c = 0; c < tries; ++c) {
    if (RelocalizeAgainst(candidates[c].kf, candidates[c].matches, cur, result)) return true;
  }
  return false;
}

// A loss that relocalisation cannot end: the camera went on into a part of the
// scene the map holds too few landmarks of (blur and bland surfaces thinned
// it). The newest keyframe still shares most of the view: a five-point pose
// between it and the frame, scaled by the map's landmarks that both see,
// gives the frame a pose in the same map and scale. The frame then becomes a
// keyframe with the new landmarks of the pair, and local BA runs. The scale is
// measured on landmarks both views see, never guessed; it carries the error
// of a median over 10-30 noisy ratios, a few percent.
bool VisualOdometry::Impl::Bridge(Frame& cur, TrackResult* result) {
  const std::vector<int> newest = SegmentKeyframes(1);
  if (newest.empty()) return false;
  const int kf = newest.front();
  const Frame& k = keyframes[kf].frame;
  const auto t0 = Clock::now();
  const auto matches =
      vo::MatchDescriptors(k.features.descriptors, {}, cur.features.descriptors, {},
                           config.max_hamming, config.ratio_test, config.cross_check);
  result->stages.matching_ms += MsSince(t0);
  if (static_cast<int>(matches.size()) < config.init_min_landmarks) return false;
  const auto t1 = Clock::now();
  std::vector<Eigen::Vector3d> b1, b2;
  for (const auto& [i, j] : matches) {
    b1.push_back(k.features.bearings[i]);
    b2.push_back(cur.features.bearings[j]);
  }
  const vo::RelativePoseResult rel = vo::EstimateRelativePose(b1, b2, ransac);
  result->stages.pose_ms += MsSince(t1);
  if (!rel.success || rel.num_inliers < config.init_min_landmarks) return false;
  // Triangulate with the unit baseline; landmarks the keyframe holds give the
  // ratio of their map depth to the triangulated one.
  const Eigen::Isometry3d cam1 = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d& cam2 = rel.cam2_from_cam1;
  struct Pair {
    int i, j;
    Eigen::Vector3d x;  // in the keyframe's camera, unit baseline
    double parallax;
  };
  std::vector<Pair> pairs;
  std::vector<double> ratios, parallax;
  for (size_t m = 0; m < matches.size(); ++m) {
    if (!rel.inliers[m]) continue;
    const auto [i, j] = matches[m];
    Eigen::Vector3d x;
    if (!vo::Triangulate(cam1, cam2, k.features.normalized[i], cur.features.normalized[j], &x))
      continue;
    if (x.z() <= 0 || (cam2 * x).z() <= 0) continue;
    pairs.push_back({i, j, x, vo::ParallaxAngle(cam1, cam2, x)});
    parallax.push_back(pairs.back().parallax);
    const int64_t id = k.landmark_of[i];
    auto it = id >= 0 ? landmarks.find(id) : landmarks.end();
    if (it == landmarks.end() || pairs.back().parallax < config.init_min_parallax_deg * kDegToRad)
      continue;
    const double z_map = (k.cam_from_world * it->second.point_in_world).z();
    if (z_map > 0) ratios.push_back(z_map / x.z());
  }
  // Too little parallax: the five-point translation, and so the scale, is noise.
  if (parallax.empty() || Median(parallax) < config.init_min_parallax_deg * kDegToRad) return false;
  if (static_cast<int>(ratios.size()) < config.min_scale_samples) return false;
  const double scale = Median(ratios);
  std::vector<double> spread;
  for (double r : ratios) spread.push_back(std::abs(r / scale - 1));
  // At 1-3 degrees of parallax single depth ratios scatter by 10-30 %; more
  // means the landmarks disagree with the pair (a wrong five-point pose).
  if (!(scale > 0) || Median(spread) > 0.25) return false;
  Eigen::Isometry3d cam2_from_cam1 = cam2;
  cam2_from_cam1.translation() *= scale;
  cur.cam_from_world = cam2_from_cam1 * k.cam_from_world;
  // The keyframe's landmarks that the pose explains are matched in the frame;
  // the other pairs with parallax become landmarks seen by both.
  const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
  const Eigen::Isometry3d world_from_k = k.cam_from_world.inverse();
  std::vector<std::pair<int, int64_t>> kept;  // (keypoint of cur, landmark id)
  std::vector<std::pair<const Pair*, Eigen::Vector3d>> fresh;  // new landmarks
  for (const Pair& p : pairs) {
    const int64_t id = k.landmark_of[p.i];
    auto it = id >= 0 ? landmarks.find(id) : landmarks.end();
    if (it != landmarks.end()) {
      if (ErrorSq(cur, p.j, cur.cam_from_world, it->second.point_in_world) <= max_err2)
        kept.push_back({p.j, id});
      continue;
    }
    if (p.parallax < config.min_triangulation_angle_deg * kDegToRad) continue;
    const Eigen::Vector3d x = world_from_k * (scale * p.x);
    if (ErrorSq(k, p.i, k.cam_from_world, x) <= max_err2 &&
        ErrorSq(cur, p.j, cur.cam_from_world, x) <= max_err2)
      fresh.push_back({&p, x});
  }
  const int n = static_cast<int>(kept.size() + fresh.size());
  if (static_cast<int>(kept.size()) < config.min_scale_samples || n < config.min_tracked_inliers)
    return false;
  const int new_kf = static_cast<int>(keyframes.size());
  cur.landmark_of.assign(cur.features.size(), -1);
  for (const auto& [j, id] : kept) {
    cur.landmark_of[j] = id;
    ++landmarks.at(id).found;
  }
  for (const auto& [p, x] : fresh) {
    Landmark l;
    l.point_in_world = x;
    l.descriptor = cur.features.descriptors.row(p->j).clone();
    l.observations = {{kf, p->i}};  // InsertKeyframe adds the frame's
    l.created_kf = new_kf;
    l.segment = segment;
    l.visible = l.found = 1;
    const int64_t lid = next_landmark_id++;
    landmarks.emplace(lid, std::move(l));
    keyframes[kf].frame.landmark_of[p->i] = lid;
    cur.landmark_of[p->j] = lid;
  }
  result->num_inliers = n;
  InsertKeyframe(cur, n, result);
  ++stats.bridges;
  return true;
}

}  // namespace s2d
