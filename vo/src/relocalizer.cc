// Relocalisation of a frame whose tracking failed: against the recent
// keyframes first (a short loss: blur, a fast turn), then against every
// keyframe of the map, ranked by descriptor matches (the camera came back to a
// place it saw long ago, or was carried elsewhere).
#include <algorithm>

#include "visual_odometry_impl.h"

namespace s2d {

using vo::Clock;
using vo::MsSince;

namespace {

// Keypoints of a keyframe that hold a live landmark.
std::vector<int> MappedKeypoints(const vo::Frame& k,
                                 const std::unordered_map<int64_t, vo::Landmark>& landmarks) {
  std::vector<int> idx;
  for (size_t i = 0; i < k.landmark_of.size(); ++i) {
    if (k.landmark_of[i] >= 0 && landmarks.count(k.landmark_of[i]))
      idx.push_back(static_cast<int>(i));
  }
  return idx;
}

}  // namespace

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
  return TrackWithGuess(cur, pose, config.search_radius_px, true, result);
}

bool VisualOdometry::Impl::Relocalize(Frame& cur, TrackResult* result) {
  const std::vector<int> recent = SegmentKeyframes(config.reloc_keyframes);
  for (int kf : recent) {
    const auto t0 = Clock::now();
    const Frame& k = keyframes[kf].frame;
    const std::vector<int> idx = MappedKeypoints(k, landmarks);
    if (static_cast<int>(idx.size()) < config.reloc_min_inliers) continue;
    const auto m = vo::MatchDescriptors(k.features.descriptors, idx, cur.features.descriptors, {},
                                        config.max_hamming, config.ratio_test, false);
    result->stages.matching_ms += MsSince(t0);
    if (static_cast<int>(m.size()) < config.reloc_min_inliers) continue;
    if (RelocalizeAgainst(kf, m, cur, result)) return true;
  }
  // The whole map: rank the older keyframes by their matches, try the best.
  // It costs a descriptor match per keyframe, so a long loss tries it only on
  // every reloc_global_every-th frame.
  if (consecutive_lost % config.reloc_global_every != 0) return false;
  const auto t0 = Clock::now();
  struct Candidate {
    int kf;
    std::vector<std::pair<int, int>> matches;
  };
  std::vector<Candidate> candidates;
  for (int kf : SegmentKeyframes(static_cast<int>(keyframes.size()))) {
    if (std::find(recent.begin(), recent.end(), kf) != recent.end()) continue;
    const Frame& k = keyframes[kf].frame;
    const std::vector<int> idx = MappedKeypoints(k, landmarks);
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

}  // namespace s2d
