// Loop closing: a new keyframe that sees a place an older keyframe of the
// same segment mapped long before. Monocular VO drifts in scale as well as in
// pose, so the correction is a similarity: the new keyframe's pose in the old
// map (P3P on the old landmarks) and the ratio of old to new landmark depth.
// A Sim(3) pose graph over the segment's keyframes (consecutive and covisible
// pairs keep their relative poses, the loop pair gets the measured one)
// spreads it over the path in between; landmarks follow the keyframe that
// made them, and the two places' landmarks merge so that tracking and BA see
// one map.
//
// Candidates: keyframes near in the map's own poses (position and viewing
// direction), which finds loops the drift has not yet carried further than
// loop_max_distance_ratio x scene depth, and those most alike in appearance
// (PlaceIndex), which finds them however far the drift went.
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "visual_odometry_impl.h"

namespace s2d {

using vo::kDegToRad;
using vo::Median;
using vo::Sim3;

std::vector<int> VisualOdometry::Impl::LoopCandidates(int kf) const {
  const Frame& f = keyframes[kf].frame;
  const double depth = MedianSceneDepth(f);
  if (!(depth > 0)) return {};
  std::unordered_map<int, int> shared;
  for (int64_t id : f.landmark_of) {
    auto it = id >= 0 ? landmarks.find(id) : landmarks.end();
    if (it == landmarks.end()) continue;
    for (const auto& obs : it->second.observations) ++shared[obs.first];
  }
  // Old enough, and not already tracked against (no loop to close).
  const auto old_and_unlinked = [&](int id) {
    if (keyframes[id].segment != segment || id > kf - config.loop_min_gap) return false;
    auto it = shared.find(id);
    return it == shared.end() || it->second < config.reloc_min_inliers;
  };
  const Eigen::Isometry3d world_from_f = f.cam_from_world.inverse();
  const double cos_max = std::cos(config.loop_max_angle_deg * kDegToRad);
  std::vector<std::pair<double, int>> near;  // (distance, keyframe)
  for (const KeyframeData& k : keyframes) {
    if (!old_and_unlinked(k.id)) continue;
    const Eigen::Isometry3d world_from_k = k.frame.cam_from_world.inverse();
    const double distance = (world_from_k.translation() - world_from_f.translation()).norm();
    if (distance > config.loop_max_distance_ratio * depth) continue;
    const double cos_angle = world_from_k.linear().col(2).dot(world_from_f.linear().col(2));
    if (cos_angle < cos_max) continue;
    near.push_back({distance, k.id});
  }
  std::sort(near.begin(), near.end());
  std::vector<int> out;
  for (const auto& [d, id] : near) {
    if (static_cast<int>(out.size()) >= 3 * config.loop_candidates) break;
    out.push_back(id);
  }
  // By appearance, wherever the drifted map puts them.
  const auto eligible = [&](int id) {
    return old_and_unlinked(id) && std::find(out.begin(), out.end(), id) == out.end();
  };
  for (const auto& [id, votes] :
       place_index.Query(f.features.descriptors, config.loop_place_candidates, eligible))
    out.push_back(id);
  return out;
}

int VisualOdometry::Impl::CloseLoop(int kf) {
  if (!config.loop_closure) return -1;
  const std::vector<int> near = LoopCandidates(kf);
  if (near.empty()) return -1;
  Frame& f = keyframes[kf].frame;
  // Rank the nearest few by descriptor matches to their landmarks.
  struct Candidate {
    int kf;
    std::vector<std::pair<int, int>> matches;  // (keypoint of the old keyframe, keypoint of f)
  };
  std::vector<Candidate> ranked;
  for (size_t c = 0; c < near.size(); ++c) {
    const Frame& k = keyframes[near[c]].frame;
    const std::vector<int> idx = MappedKeypoints(k);
    if (static_cast<int>(idx.size()) < config.loop_min_inliers) continue;
    auto m = vo::MatchDescriptors(k.features.descriptors, idx, f.features.descriptors, {},
                                  config.max_hamming, config.ratio_test, false);
    if (static_cast<int>(m.size()) >= config.reloc_min_inliers)
      ranked.push_back({near[c], std::move(m)});
  }
  std::sort(ranked.begin(), ranked.end(), [](const Candidate& a, const Candidate& b) {
    return a.matches.size() > b.matches.size();
  });
  const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
  for (size_t c = 0; c < ranked.size() && c < static_cast<size_t>(config.loop_candidates); ++c) {
    const int old_kf = ranked[c].kf;
    const Frame& k = keyframes[old_kf].frame;
    std::vector<int64_t> match(f.features.size(), -1);
    for (const auto& [i, j] : ranked[c].matches) match[j] = k.landmark_of[i];
    Eigen::Isometry3d pose = k.cam_from_world;
    if (PoseFromMatches(f, &match, true, &pose, false, 2, &reloc_ransac, config.reloc_min_inliers) <
        config.reloc_min_inliers)
      continue;
    // The old place's local map, searched from that pose.
    std::vector<int64_t> ids;
    const int stamp = ++query_stamp;
    std::vector<int> old_kfs = CovisibleKeyframes(old_kf, 5);
    old_kfs.push_back(old_kf);
    for (int o : old_kfs) {
      for (int64_t id : keyframes[o].frame.landmark_of) {
        auto it = id >= 0 ? landmarks.find(id) : landmarks.end();
        if (it == landmarks.end() || it->second.stamp == stamp) continue;
        if (it->second.created_kf > kf - config.loop_min_gap) continue;  // not the old map
        it->second.stamp = stamp;
        ids.push_back(id);
      }
    }
    match = SearchByProjection(f, pose, ids, config.search_radius_px, false);
    const int n =
        PoseFromMatches(f, &match, false, &pose, true, 2, nullptr, config.loop_min_inliers);
    if (n < config.loop_min_inliers) continue;
    // Scale: old landmark depth over new landmark depth at the same keypoints.
    std::vector<double> ratios;
    for (size_t j = 0; j < match.size(); ++j) {
      const int64_t cur_id = f.landmark_of[j];
      if (match[j] < 0 || cur_id < 0 || cur_id == match[j] || !landmarks.count(cur_id)) continue;
      const double z_old = (pose * landmarks.at(match[j]).point_in_world).z();
      const double z_new = (f.cam_from_world * landmarks.at(cur_id).point_in_world).z();
      if (z_old > 0 && z_new > 0) ratios.push_back(z_old / z_new);
    }
    if (static_cast<int>(ratios.size()) < config.min_scale_samples) continue;
    const double scale = Median(ratios);
    if (!(std::abs(std::log(scale)) < std::log(1.0 + config.loop_max_scale_change))) continue;
    WaitBa();  // a BA in flight would overwrite the correction
    if (!CorrectLoop(kf, old_kf, Sim3::FromIsometry(pose.inverse(), scale), n)) continue;
    // One map: the matched old landmarks replace the new ones at those keypoints.
    for (size_t j = 0; j < match.size(); ++j) {
      const int64_t old_id = match[j];
      if (old_id < 0 || !landmarks.count(old_id)) continue;
      const int64_t cur_id = f.landmark_of[j];
      if (cur_id == old_id) continue;
      if (cur_id >= 0 && landmarks.count(cur_id)) {
        MergeLandmarks(old_id, cur_id);
        continue;
      }
      Landmark& l = landmarks.at(old_id);
      const bool seen = std::any_of(l.observations.begin(), l.observations.end(),
                                    [kf](const auto& o) { return o.first == kf; });
      if (seen || ErrorSq(f, static_cast<int>(j), f.cam_from_world, l.point_in_world) > max_err2)
        continue;
      f.landmark_of[j] = old_id;
      l.observations.push_back({kf, static_cast<int>(j)});
    }
    for (int k2 : CovisibleKeyframes(kf, 5)) FuseInto(ids, k2);
    // The pose graph spread the correction evenly; BA over the whole segment
    // puts it where the landmarks hold the poses least.
    if (config.loop_global_ba) GlobalBa(0, /*record_time=*/true);
    ++stats.loop_closures;
    return k.index;
  }
  return -1;
}

int VisualOdometry::Impl::SharedLandmarks(int a, int b) const {
  int n = 0;
  for (int64_t id : keyframes[a].frame.landmark_of) {
    auto it = id >= 0 ? landmarks.find(id) : landmarks.end();
    if (it == landmarks.end()) continue;
    n += std::any_of(it->second.observations.begin(), it->second.observations.end(),
                     [b](const auto& o) { return o.first == b; });
  }
  return n;
}

bool VisualOdometry::Impl::CorrectLoop(int kf, int old_kf, const Sim3& kf_world_from_cam,
                                       int loop_inliers) {
  std::vector<int> nodes = SegmentKeyframes(static_cast<int>(keyframes.size()));
  std::reverse(nodes.begin(), nodes.end());  // oldest first: node 0 is the gauge
  std::unordered_map<int, int> node_of;
  vo::PoseGraph graph;
  for (int k : nodes) {
    node_of[k] = static_cast<int>(graph.world_from_cam.size());
    graph.world_from_cam.push_back(Sim3::FromIsometry(keyframes[k].frame.cam_from_world.inverse()));
    graph.fixed.push_back(graph.world_from_cam.size() == 1);
  }
  const std::vector<Sim3> before = graph.world_from_cam;
  // Consecutive keyframes keep their relative pose, as firmly as the
  // landmarks they share hold it (a relative pose from n points is good to
  // about 1 / sqrt(n)): the correction goes where tracking was weak.
  for (size_t n = 1; n < nodes.size(); ++n) {
    const int a = static_cast<int>(n) - 1, b = static_cast<int>(n);
    const int shared = SharedLandmarks(nodes[a], nodes[b]);
    graph.edges.push_back({a, b, before[a].Inverse() * before[b], std::sqrt(std::max(shared, 1))});
  }
  const int i_old = node_of.at(old_kf), i_new = node_of.at(kf);
  graph.edges.push_back({i_old, i_new, before[i_old].Inverse() * kf_world_from_cam,
                         std::sqrt(static_cast<double>(loop_inliers))});
  graph.world_from_cam[i_new] = kf_world_from_cam;
  graph.translation_unit = std::max(MedianSceneDepth(keyframes[kf].frame), 1e-6);
  const vo::PoseGraphSummary summary = vo::OptimizePoseGraph(50, &graph);
  if (!summary.usable) return false;
  const std::vector<Sim3>& after = graph.world_from_cam;
  // Landmarks move with the keyframe that made them (or first saw them).
  for (auto& [id, l] : landmarks) {
    if (l.segment != segment) continue;
    auto it = node_of.find(l.created_kf);
    if (it == node_of.end() && !l.observations.empty()) it = node_of.find(l.observations[0].first);
    if (it == node_of.end()) continue;
    l.point_in_world = after[it->second] * (before[it->second].Inverse() * l.point_in_world);
  }
  for (int k : nodes) {
    keyframes[k].frame.cam_from_world = after[node_of[k]].Isometry().inverse();
    keyframes[k].depth_scale *= after[node_of[k]].scale;
  }
  // Frames hold their pose relative to a keyframe, in that keyframe's scale.
  for (PoseRecord& r : poses) {
    auto it = node_of.find(r.ref_kf);
    if (it != node_of.end()) r.cam_from_ref.translation() *= after[it->second].scale;
  }
  if (velocity) velocity->translation() *= after[i_new].scale;
  return true;
}

}  // namespace s2d
