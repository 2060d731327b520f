// Keyframe decision and insertion, triangulation of new landmarks, culling,
// local bundle adjustment (on the tracking thread or its own).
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

bool VisualOdometry::Impl::NeedKeyframe(const Frame& cur, int inliers) const {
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
std::vector<std::pair<int, int>> VisualOdometry::Impl::EpipolarMatches(const Frame& f, const Frame& g,
                                                 const std::vector<int>& a,
                                                 const std::vector<int>& b) const {
  const Eigen::Isometry3d g_from_f = g.cam_from_world * f.cam_from_world.inverse();
  const Eigen::Vector3d t = g_from_f.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d e = tx * g_from_f.rotation();
  const double max_dist =
      2.0 * config.ransac_threshold_px / (0.5 * (fx + fy));  // normalised units
  // Only the part of the line where a point of f's depth range would be: a
  // long line offers many look-alikes, and the ratio test then refuses the
  // true match.
  double z_near = 0, z_far = 0;
  EpipolarDepthRange(f, &z_near, &z_far);
  std::vector<int> best_for_b(g.features.size(), 1 << 20);
  std::vector<std::pair<int, int>> candidates;  // (i, j)
  std::vector<int> cand_dist;
  for (int i : a) {
    const Eigen::Vector2d& nf = f.features.normalized[i];
    const Eigen::Vector3d ray(nf.x(), nf.y(), 1.0);
    const Eigen::Vector3d l = e * ray;
    const double norm = std::hypot(l.x(), l.y());
    if (!(norm > 1e-12)) continue;
    // The segment s0 -> s1 in g's normalised plane, when both ends lie in front of g.
    const Eigen::Vector3d near = g_from_f * (z_near * ray), far = g_from_f * (z_far * ray);
    Eigen::Vector2d s0 = Eigen::Vector2d::Zero(), seg = Eigen::Vector2d::Zero();
    if (z_near > 0 && near.z() > 1e-6 && far.z() > 1e-6) {
      s0 = near.head<2>() / near.z();
      seg = far.head<2>() / far.z() - s0;
    }
    const double seg_len2 = seg.squaredNorm();  // 0: the whole line
    const double slack = seg_len2 > 0 ? max_dist / std::sqrt(seg_len2) : 0;
    BestTwoMatches m;
    for (int j : b) {
      const Eigen::Vector2d& ng = g.features.normalized[j];
      if (std::abs(l.x() * ng.x() + l.y() * ng.y() + l.z()) > max_dist * norm) continue;
      if (seg_len2 > 0) {
        const double t = (ng - s0).dot(seg) / seg_len2;
        if (t < -slack || t > 1 + slack) continue;
      }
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

void VisualOdometry::Impl::EpipolarDepthRange(const Frame& f, double* z_near, double* z_far) const {
  *z_near = *z_far = 0;  // unbounded
  if (config.epipolar_depth_margin <= 0) return;
  std::vector<double> z = LandmarkDepths(f);
  if (static_cast<int>(z.size()) < config.min_scale_samples) return;
  std::sort(z.begin(), z.end());
  const double lo = z[z.size() / 20], hi = z[z.size() - 1 - z.size() / 20];
  *z_near = lo / config.epipolar_depth_margin;
  *z_far = hi * config.epipolar_depth_margin;
}

std::vector<int> VisualOdometry::Impl::TriangulationNeighbours(const Frame& cur) const {
  std::unordered_map<int, int> shared;  // keyframe -> landmarks shared with cur
  for (int64_t id : cur.landmark_of) {
    if (id < 0) continue;
    auto it = landmarks.find(id);
    if (it == landmarks.end()) continue;
    for (const auto& obs : it->second.observations) ++shared[obs.first];
  }
  const Eigen::Vector3d centre = cur.cam_from_world.inverse().translation();
  const double min_baseline = config.kf_min_translation_ratio * 0.5 * MedianSceneDepth(cur);
  std::vector<std::pair<int, int>> ranked;  // (shared, keyframe)
  for (int kf : SegmentKeyframes(config.triangulation_window)) {
    auto it = shared.find(kf);
    if (it == shared.end() || it->second < config.min_tracked_inliers / 2) continue;
    const double baseline =
        (keyframes[kf].frame.cam_from_world.inverse().translation() - centre).norm();
    if (baseline < min_baseline) continue;  // too little parallax to triangulate
    ranked.push_back({it->second, kf});
  }
  std::sort(ranked.begin(), ranked.end(), std::greater<>());
  std::vector<int> out;
  for (const auto& [n, kf] : ranked) {
    if (static_cast<int>(out.size()) >= config.triangulation_neighbours) break;
    out.push_back(kf);
  }
  return out;
}

std::vector<int> VisualOdometry::Impl::CovisibleKeyframes(int kf, int count) const {
  std::unordered_map<int, int> shared;
  for (int64_t id : keyframes[kf].frame.landmark_of) {
    auto it = id >= 0 ? landmarks.find(id) : landmarks.end();
    if (it == landmarks.end()) continue;
    for (const auto& obs : it->second.observations)
      if (obs.first != kf && keyframes[obs.first].segment == segment) ++shared[obs.first];
  }
  std::vector<std::pair<int, int>> ranked;  // (shared, keyframe)
  for (const auto& [k, n] : shared) ranked.push_back({n, k});
  std::sort(ranked.begin(), ranked.end(), std::greater<>());
  std::vector<int> out;
  for (const auto& [n, k] : ranked) {
    if (static_cast<int>(out.size()) >= count) break;
    out.push_back(k);
  }
  return out;
}

bool VisualOdometry::Impl::MergeLandmarks(int64_t a, int64_t b) {
  Landmark* keep = &landmarks.at(a);
  Landmark* drop = &landmarks.at(b);
  if (drop->observations.size() > keep->observations.size()) {
    std::swap(a, b);
    std::swap(keep, drop);
  }
  // The kept point must explain every observation it takes over: two
  // landmarks with alike descriptors near one keypoint may be two points.
  const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
  for (const auto& [kf, kp] : drop->observations) {
    const Frame& f = keyframes[kf].frame;
    if (ErrorSq(f, kp, f.cam_from_world, keep->point_in_world) > max_err2) return false;
  }
  for (const auto& [kf, kp] : drop->observations) {
    int64_t& slot = keyframes[kf].frame.landmark_of[kp];
    if (slot != b) continue;
    const bool seen = std::any_of(keep->observations.begin(), keep->observations.end(),
                                  [kf = kf](const auto& o) { return o.first == kf; });
    if (seen) {
      slot = -1;  // one landmark per keyframe: the kept one's observation stays
      continue;
    }
    slot = a;
    keep->observations.push_back({kf, kp});
  }
  keep->visible += drop->visible;
  keep->found += drop->found;
  keep->depth_anchored = keep->depth_anchored || drop->depth_anchored;
  keep->created_kf = std::min(keep->created_kf, drop->created_kf);
  drop->observations.clear();
  landmarks.erase(b);
  return true;
}

int VisualOdometry::Impl::FuseInto(const std::vector<int64_t>& ids, int kf) {
  Frame& g = keyframes[kf].frame;
  const double max_err2 = config.max_reprojection_error_px * config.max_reprojection_error_px;
  const Eigen::Vector4d& b = extractor.bounds();
  std::vector<int> cand;
  int fused = 0;
  for (int64_t id : ids) {
    auto it = landmarks.find(id);
    if (it == landmarks.end()) continue;  // merged away earlier in this loop
    Landmark& l = it->second;
    if (std::any_of(l.observations.begin(), l.observations.end(),
                    [kf](const auto& o) { return o.first == kf; }))
      continue;
    const Eigen::Vector3d p = g.cam_from_world * l.point_in_world;
    if (!(p.z() > 1e-3)) continue;
    const Eigen::Vector2d px(fx * p.x() / p.z() + camera.cx(), fy * p.y() / p.z() + camera.cy());
    if (px.x() < b[0] || px.y() < b[1] || px.x() > b[2] || px.y() > b[3]) continue;
    g.features.InRadius(px, 2 * config.max_reprojection_error_px, &cand);
    BestTwoMatches m;
    for (int k : cand) m.Offer(vo::Hamming(l.descriptor, 0, g.features.descriptors, k), k);
    if (!m.Accepted(config.max_hamming, config.ratio_test)) continue;
    if (ErrorSq(g, m.index, g.cam_from_world, l.point_in_world) > max_err2) continue;
    const int64_t there = g.landmark_of[m.index];
    if (there == id) continue;
    if (there < 0) {
      l.observations.push_back({kf, m.index});
      g.landmark_of[m.index] = id;
    } else if (!MergeLandmarks(there, id)) {
      continue;
    }
    ++fused;
  }
  return fused;
}

// The landmarks both keyframes see, triangulated again from the pair: with
// too short a baseline for the poses' noise (a camera nearly at rest), their
// depth comes out off the map's, and so would the new landmarks'.
bool VisualOdometry::Impl::PairAgreesWithMap(const Frame& f, const Frame& g) const {
  if (config.triangulation_max_pair_scale_error <= 0) return true;
  std::unordered_map<int64_t, int> in_g;  // landmark -> keypoint of g
  for (size_t j = 0; j < g.landmark_of.size(); ++j)
    if (g.landmark_of[j] >= 0) in_g[g.landmark_of[j]] = static_cast<int>(j);
  std::vector<double> ratios;
  for (size_t i = 0; i < f.landmark_of.size(); ++i) {
    auto it = f.landmark_of[i] >= 0 ? in_g.find(f.landmark_of[i]) : in_g.end();
    auto l = it != in_g.end() ? landmarks.find(it->first) : landmarks.end();
    if (l == landmarks.end()) continue;
    Eigen::Vector3d x;
    if (!vo::Triangulate(f.cam_from_world, g.cam_from_world, f.features.normalized[i],
                         g.features.normalized[it->second], &x) ||
        vo::ParallaxAngle(f.cam_from_world, g.cam_from_world, x) <
            config.min_triangulation_angle_deg * kDegToRad)
      continue;
    const double z_map = (f.cam_from_world * l->second.point_in_world).z();
    const double z_pair = (f.cam_from_world * x).z();
    if (z_map > 0 && z_pair > 0) ratios.push_back(z_pair / z_map);
  }
  if (static_cast<int>(ratios.size()) < config.min_scale_samples) return true;  // nothing to go by
  return std::abs(Median(ratios) - 1) < config.triangulation_max_pair_scale_error;
}

void VisualOdometry::Impl::InsertKeyframe(Frame& cur, int inliers, TrackResult* result) {
  const auto t0 = Clock::now();
  cur.rgb = cur.rgb.clone();
  cur.depth = cur.depth.clone();
  const std::vector<int> neighbours = TriangulationNeighbours(cur);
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
    if (!PairAgreesWithMap(f, g)) continue;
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
  if (config.fuse_neighbours > 0) {
    const std::vector<int> covisible = CovisibleKeyframes(id, config.fuse_neighbours);
    std::vector<int64_t> mine, theirs;
    for (int64_t lid : f.landmark_of)
      if (lid >= 0) mine.push_back(lid);
    for (int k : covisible) {
      FuseInto(mine, k);
      for (int64_t lid : keyframes[k].frame.landmark_of)
        if (lid >= 0) theirs.push_back(lid);
    }
    std::sort(theirs.begin(), theirs.end());
    theirs.erase(std::unique(theirs.begin(), theirs.end()), theirs.end());
    FuseInto(theirs, id);
  }
  // Culling: landmarks rarely found where they should be visible, or seen by too few keyframes.
  std::vector<int64_t> dead;
  for (auto& [lid, l] : landmarks) {
    if (l.segment != segment) continue;
    const int age = id - l.created_kf;
    if (age < config.cull_after_keyframes) continue;
    const bool few_observations =
        !l.depth_anchored &&
        static_cast<int>(l.observations.size()) < config.min_landmark_observations;
    if (few_observations ||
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
  const auto t2 = Clock::now();
  if (const int onto = CloseLoop(id); onto >= 0) {
    result->loop_closed = true;
    result->loop_onto_frame = onto;
    cur.cam_from_world = f.cam_from_world;
    cur.landmark_of = f.landmark_of;
  }
  old_place_keyframes = OldPlaceKeyframes(id);
  result->stages.mapping_ms += MsSince(t2);
  if (callback) callback(PublicKeyframe(keyframes[id]));
}

// Measured depth priors of the observations of camera `c` (a keyframe with metric depth).
// A keypoint on a depth edge reads the depth of the other surface: such
// measurements disagree with the map by far more than its scale error.
bool VisualOdometry::Impl::DepthAgrees(double measured, double estimated) {
  return measured > 0 && std::abs(estimated - measured) < 0.15 * measured;
}

void VisualOdometry::Impl::AddDepthPriors(const Frame& f, int c, const std::vector<std::pair<int, int>>& kp_point,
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
// window's scale tied to the map instead of letting it float; those of a
// place mapped long before come first. Keyframes with measured depth add
// depth priors.
vo::BaJob VisualOdometry::Impl::MakeBaJob(const std::vector<int>& window) const {
  BaJob job;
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
  // Fixed observers: older keyframes seeing the window's landmarks, at most
  // ba_max_observers of them.
  std::vector<std::pair<int, std::pair<int, int>>> outside;  // (kf, (keypoint, point))
  for (size_t p = 0; p < job.landmark_ids.size(); ++p) {
    for (const auto& [kf, kp] : landmarks.at(job.landmark_ids[p]).observations) {
      if (cam_index.count(kf) || keyframes[kf].segment != segment) continue;
      if (keyframes[kf].frame.landmark_of[kp] != job.landmark_ids[p]) continue;
      outside.push_back({kf, {kp, static_cast<int>(p)}});
    }
  }
  // Keyframes of a place mapped long before first (a loop closing or a
  // relocalisation linked the window to them: they hold the scale the map
  // had there, which the newest keyframes drift with), then the newest.
  const int old_before = window.front() - config.loop_min_gap;
  std::sort(outside.begin(), outside.end(), [&](const auto& a, const auto& b) {
    const bool a_old = a.first <= old_before, b_old = b.first <= old_before;
    return a_old != b_old ? a_old : a.first > b.first;
  });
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
  return job;
}

void VisualOdometry::Impl::StartLocalBa() {
  WaitBa();  // one BA at a time; never drop a finished one
  const std::vector<int> window = SegmentKeyframes(config.ba_window);  // newest first
  if (window.size() < 2) return;
  BaJob job = MakeBaJob(window);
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

double VisualOdometry::Impl::GlobalBa(int iterations, bool record_time) {
  const std::vector<int> all = SegmentKeyframes(static_cast<int>(keyframes.size()));
  if (all.size() < 2) return 0;
  const auto t0 = Clock::now();
  BaJob job = MakeBaJob(all);
  vo::BundleAdjust(fx, fy, config.huber_px, iterations > 0 ? iterations : 2 * config.ba_iterations,
                   &job.problem);
  job.ms = MsSince(t0);
  ApplyBa(std::move(job), record_time);
  return MsSince(t0);
}

double VisualOdometry::Impl::FocalScale(int iterations) const {
  const std::vector<int> all = SegmentKeyframes(static_cast<int>(keyframes.size()));
  if (all.size() < 2) return 0;
  BaJob job = MakeBaJob(all);
  job.problem.focal_scale = 1.0;
  const vo::BaSummary summary = vo::BundleAdjust(fx, fy, config.huber_px, iterations, &job.problem);
  return summary.usable ? *job.problem.focal_scale : 0;
}

void VisualOdometry::Impl::ApplyBa(BaJob job, bool record_time) {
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
    if (l.observations.size() < (l.depth_anchored ? 1u : 2u)) RemoveLandmark(job.landmark_ids[p]);
  }
  if (record_time) t_ba.push_back(job.ms);
}

void VisualOdometry::Impl::PollBa() {
  if (ba_future.valid() &&
      ba_future.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    ApplyBa(ba_future.get());
  }
}

void VisualOdometry::Impl::WaitBa() {
  if (ba_future.valid()) ApplyBa(ba_future.get());
}

}  // namespace s2d
