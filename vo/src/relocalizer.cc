// Relocalisation of a frame whose tracking failed.
#include "visual_odometry_impl.h"

#include <algorithm>

#include "s2d/core/error.h"

namespace s2d {

using vo::Clock;
using vo::kDegToRad;
using vo::Median;
using vo::MsSince;

// Brute-force matching against recent keyframes (no prediction).
bool VisualOdometry::Impl::Relocalize(Frame& cur, TrackResult* result) {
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

}  // namespace s2d
