// The full VO on a rendered synthetic sequence (core/synthetic.h) and on bad input.
#include "s2d/vo/visual_odometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <map>
#include <cstdio>
#include <cstdlib>
#include <optional>

#include "s2d/core/error.h"
#include "s2d/core/metrics.h"
#include "s2d/core/pose.h"
#include "s2d/core/synthetic.h"

namespace s2d {
namespace {

// 300 frames at 320x240 (rescaled NYU intrinsics) keep the test fast; rendered
// once and shared by the tests below.
struct SynthSequence {
  std::optional<SyntheticScene> scene;
  PinholeCamera camera;
  Trajectory gt;
  std::vector<RgbdFrame> frames;
};

const SynthSequence& Sequence() {
  static const SynthSequence* seq = [] {
    auto* s = new SynthSequence;
    SynthConfig config;
    config.seed = 3;
    config.num_frames = 300;
    config.width = 320;
    config.height = 240;
    const SyntheticScene scene = SyntheticScene::Generate(config, config.seed);
    s->scene = scene;
    s->camera = config.Camera();
    s->gt = scene.MakeTrajectory(config);
    for (const StampedPose& p : s->gt) {
      RgbdFrame f = scene.Render(s->camera, p.world_from_cam, 2);
      f.timestamp = p.timestamp;
      s->frames.push_back(std::move(f));
    }
    return s;
  }();
  return *seq;
}

VoConfig TestConfig() {
  VoConfig c;
  c.num_features = 800;  // 320x240
  c.init_min_matches = 60;
  c.init_min_landmarks = 50;
  return c;
}

bool AllFinite(const Trajectory& t) {
  for (const auto& p : t) {
    if (!p.world_from_cam.matrix().allFinite() || !std::isfinite(p.timestamp)) return false;
  }
  return true;
}

TEST(VisualOdometry, SyntheticSequenceWithFirstFrameDepth) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  int callbacks = 0, young = 0, older = 0;
  vo.SetKeyframeCallback([&](const Keyframe& kf) {
    ++callbacks;
    EXPECT_FALSE(kf.rgb.empty());
    EXPECT_TRUE(kf.world_from_cam.matrix().allFinite());
    // How established each landmark is when the keyframe is published: the
    // first keyframe's come from the depth given; a triangulated one has at
    // least the pair it was made from.
    for (const LandmarkObservation& o : kf.landmarks) {
      if (kf.frame_index == 0) {
        EXPECT_TRUE(o.from_measured_depth);
        EXPECT_EQ(o.num_keyframes, 1);
      } else if (!o.from_measured_depth) {
        EXPECT_GE(o.num_keyframes, 2);
        (o.num_keyframes == 2 ? young : older) += 1;
        EXPECT_GT(o.parallax_deg, 0.5 * TestConfig().min_triangulation_angle_deg);
      }
    }
  });
  int lost = 0;
  for (size_t i = 0; i < seq.frames.size(); ++i) {
    const TrackResult r = vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp,
                                   i == 0 ? seq.frames[0].depth : cv::Mat());
    lost += r.status == TrackStatus::kLost;
    // The first frame's depth is the map: tracking starts at frame 1.
    if (i == 0) EXPECT_EQ(r.status, TrackStatus::kReinitialized);
    if (i == 1) EXPECT_EQ(r.status, TrackStatus::kOk);
    if (std::getenv("S2D_VO_TRACE")) {
      std::printf("frame %zu %s inl %d feat %d kf %d ms %.1f\n", i, TrackStatusName(r.status),
                  r.num_inliers, r.num_features, r.is_keyframe, r.elapsed_ms);
    }
    ASSERT_TRUE(r.world_from_cam.matrix().allFinite());
  }
  const VoStatistics stats = vo.Statistics();
  const Trajectory est = vo.TrajectoryEstimate();
  const TrajectoryErrors e = EvaluateTrajectory(seq.gt, est);
  std::printf(
      "frames %d ok %d lost %d init %d reinit %d backfilled %d poses %zu kf %d landmarks %d | ATE "
      "sim3 "
      "%.4f m, path %.3f m (%.2f %%), scale %.4f, RPE %.4f m %.3f deg\n",
      stats.frames, stats.ok, stats.lost, stats.initializing, stats.reinitializations,
      stats.backfilled, est.size(), stats.keyframes, stats.landmarks, e.ate_sim3_rmse,
      e.gt_path_length, 100 * e.ate_sim3_rmse / e.gt_path_length, e.sim3_scale, e.rpe_trans_rmse,
      e.rpe_rot_rmse_deg);
  if (const char* dump = std::getenv("S2D_VO_DUMP")) {
    WriteTumTrajectory(std::string(dump) + "_est.txt", est);
    WriteTumTrajectory(std::string(dump) + "_gt.txt", seq.gt);
  }
  if (std::getenv("S2D_VO_TRACE")) {
    for (size_t n : {20, 40, 80, 120, 160, 200, 250, 300}) {
      Trajectory part;
      for (const auto& p : est)
        if (p.timestamp < seq.gt[n - 1].timestamp + 1e-6) part.push_back(p);
      const TrajectoryErrors pe =
          EvaluateTrajectory(Trajectory(seq.gt.begin(), seq.gt.begin() + n), part);
      std::printf("prefix %zu: ATE %.4f scale %.4f path %.3f\n", n, pe.ate_sim3_rmse, pe.sim3_scale,
                  pe.gt_path_length);
    }
  }
  EXPECT_EQ(lost, 0);
  EXPECT_EQ(stats.reinitializations, 1);
  EXPECT_EQ(vo.Scale(), MapScale::kFirstKeyframeDepth);
  EXPECT_TRUE(AllFinite(est));
  // Every frame has a pose, none invented.
  EXPECT_EQ(stats.initializing, 0);
  EXPECT_EQ(static_cast<int>(est.size()), stats.ok + stats.reinitializations);
  EXPECT_EQ(est.size(), seq.frames.size());
  EXPECT_LE(e.ate_sim3_rmse, 0.01 * e.gt_path_length);
  // The metric scale of the first frame's depth holds over the 3.5 m path.
  EXPECT_NEAR(e.sim3_scale, 1.0, 0.02);
  const auto kfs = vo.Keyframes();
  EXPECT_EQ(callbacks, static_cast<int>(kfs.size()));
  EXPECT_GT(young, 0);
  EXPECT_GT(older, 0);
  ASSERT_GE(kfs.size(), 5u);
  // Landmarks reproject onto their pixels in the keyframe that observes them.
  int checked = 0;
  for (const Keyframe& kf : kfs) {
    for (const LandmarkObservation& o : kf.landmarks) {
      Eigen::Vector2d px;
      ASSERT_TRUE(seq.camera.Project(kf.world_from_cam.inverse() * o.point_in_world, &px));
      // Errors are judged in units of the keypoint's pyramid-level sigma.
      EXPECT_GE(o.pixel_sigma, 1.0);
      EXPECT_LT((px - o.pixel).norm(),
                TestConfig().max_reprojection_error_px * o.pixel_sigma + 1e-6);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  // Parallax: the widest angle between the rays of the keyframes that list a landmark.
  std::map<int64_t, std::vector<Eigen::Vector3d>> observers;
  for (const Keyframe& kf : kfs)
    for (const LandmarkObservation& o : kf.landmarks)
      observers[o.landmark_id].push_back(kf.world_from_cam.translation());
  int with_parallax = 0;
  for (const Keyframe& kf : kfs) {
    for (const LandmarkObservation& o : kf.landmarks) {
      double widest = 0;
      const auto& centres = observers[o.landmark_id];
      for (size_t a = 0; a < centres.size(); ++a)
        for (size_t b = a + 1; b < centres.size(); ++b) {
          const Eigen::Vector3d ra = (o.point_in_world - centres[a]).normalized();
          const Eigen::Vector3d rb = (o.point_in_world - centres[b]).normalized();
          widest = std::max(widest, std::acos(std::clamp(ra.dot(rb), -1.0, 1.0)) * 180 / M_PI);
        }
      ASSERT_NEAR(o.parallax_deg, widest, 1e-6) << "landmark " << o.landmark_id;
      ++with_parallax;
    }
  }
  EXPECT_GT(with_parallax, 1000);
}

// Map-point fusion: the keyframes share more of their landmarks (each seen by
// more keyframes, fewer landmarks for the same surfaces), and the trajectory
// stays as accurate. Every keyframe still holds each landmark at most once.
TEST(VisualOdometry, FusionMergesLandmarksSeenTwice) {
  const SynthSequence& seq = Sequence();
  struct Outcome {
    double observations_per_landmark = 0;
    double ate_percent = 0;
    int lost = 0;
  };
  auto run = [&](int fuse) {
    VoConfig config = TestConfig();
    config.fuse_neighbours = fuse;
    VisualOdometry vo(seq.camera, config);
    Outcome out;
    for (size_t i = 0; i < seq.frames.size(); ++i) {
      const TrackResult r = vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp,
                                     i == 0 ? seq.frames[0].depth : cv::Mat());
      out.lost += r.status == TrackStatus::kLost;
    }
    std::map<int64_t, int> seen_by;
    for (const Keyframe& kf : vo.Keyframes()) {
      std::set<int64_t> ids;
      for (const LandmarkObservation& o : kf.landmarks) {
        EXPECT_TRUE(ids.insert(o.landmark_id).second) << "keyframe " << kf.frame_index;
        ++seen_by[o.landmark_id];
      }
    }
    int total = 0;
    for (const auto& [id, n] : seen_by) total += n;
    out.observations_per_landmark = static_cast<double>(total) / std::max<size_t>(1, seen_by.size());
    const TrajectoryErrors e = EvaluateTrajectory(seq.gt, vo.TrajectoryEstimate());
    out.ate_percent = 100 * e.ate_sim3_rmse / e.gt_path_length;
    return out;
  };
  const Outcome plain = run(0), fused = run(5);
  std::printf("observations per landmark %.2f -> %.2f, ATE %.2f -> %.2f %%\n",
              plain.observations_per_landmark, fused.observations_per_landmark, plain.ate_percent,
              fused.ate_percent);
  EXPECT_EQ(fused.lost, 0);
  EXPECT_GT(fused.observations_per_landmark, 1.1 * plain.observations_per_landmark);
  EXPECT_LT(fused.ate_percent, 1.0);
}

// The five-point initialisation without depth still works: it waits for
// parallax, then localises the frames it skipped.
TEST(VisualOdometry, TwoViewInitialisationWithoutDepth) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  for (size_t i = 0; i < 120; ++i) vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp);
  const VoStatistics stats = vo.Statistics();
  EXPECT_GE(stats.initializing, 5);
  EXPECT_EQ(stats.reinitializations, 1);
  EXPECT_EQ(static_cast<int>(vo.TrajectoryEstimate().size()),
            stats.ok + 2 * stats.reinitializations + stats.backfilled);
}

// Kidnap: 20 frames are skipped, then the camera is carried back to where the
// sequence started. The VO relocalises into the same map each time (no new
// segment; the second time against old keyframes, not the recent ones) and
// keeps the metric scale of the first frame's depth.
TEST(VisualOdometry, KidnapRelocalisesIntoTheSameMap) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  constexpr double kRevisitDt = 1000;  // the revisit's timestamps, shifted to stay unique
  std::vector<TrackStatus> revisit;
  for (size_t i = 0; i < 220; ++i) {
    if (i >= 120 && i < 140) continue;
    vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp, i == 0 ? seq.frames[0].depth : cv::Mat());
  }
  const int relocalisations_before = vo.Statistics().relocalizations;
  for (size_t i = 20; i < 60; ++i) {
    revisit.push_back(vo.Track(seq.frames[i].rgb, kRevisitDt + seq.frames[i].timestamp).status);
  }
  const VoStatistics stats = vo.Statistics();
  std::printf("kidnap: ok %d lost %d segments %d relocalisations %d (%d at the revisit)\n",
              stats.ok, stats.lost, stats.reinitializations, stats.relocalizations,
              stats.relocalizations - relocalisations_before);
  EXPECT_EQ(stats.reinitializations, 1);
  EXPECT_LE(stats.lost, 3);
  EXPECT_GE(stats.relocalizations - relocalisations_before, 1);
  int revisit_ok = 0;
  for (TrackStatus s : revisit) revisit_ok += s == TrackStatus::kOk;
  EXPECT_GE(revisit_ok, 38);
  const Trajectory est = vo.TrajectoryEstimate();
  Trajectory gt = seq.gt;
  for (size_t i = 20; i < 60; ++i) gt.push_back({kRevisitDt + seq.gt[i].timestamp, seq.gt[i].world_from_cam});
  const auto part = [](const Trajectory& t, double from, double to) {
    Trajectory out;
    for (const StampedPose& p : t) {
      if (p.timestamp >= from - 1e-6 && p.timestamp <= to + 1e-6) out.push_back(p);
    }
    return out;
  };
  const double t119 = seq.gt[119].timestamp, t140 = seq.gt[140].timestamp;
  const TrajectoryErrors before = EvaluateTrajectory(part(gt, 0, t119), part(est, 0, t119));
  const TrajectoryErrors after =
      EvaluateTrajectory(part(gt, t140, seq.gt[219].timestamp), part(est, t140, seq.gt[219].timestamp));
  // One alignment over everything, the revisit included: a pose placed in a
  // new frame or scale after either kidnap would show as a large ATE.
  const TrajectoryErrors all = EvaluateTrajectory(gt, est);
  std::printf("kidnap: scale before %.4f after %.4f, ATE %.4f m of %.3f m, %zu poses\n",
              before.sim3_scale, after.sim3_scale, all.ate_sim3_rmse, all.gt_path_length,
              all.matched_poses);
  EXPECT_GE(after.matched_poses, 75u);
  EXPECT_NEAR(after.sim3_scale / before.sim3_scale, 1.0, 0.02);
  EXPECT_LE(all.ate_sim3_rmse, 0.01 * all.gt_path_length);
}

// Seed 1's orbit comes back to its start at about frame 340 (640x480: at
// 320x240 the VO loses too many frames on this room). Without a loop closure
// the map's scale drifts by 5 % on the way; the loop back onto frame 0's
// landmarks takes most of it out, also when the candidates come from
// appearance alone (PlaceIndex).
TEST(VisualOdometry, LoopClosurePullsTheDriftBack) {
  SynthConfig config;
  config.seed = 1;
  config.num_frames = 380;
  const SyntheticScene scene = SyntheticScene::Generate(config, config.seed);
  const PinholeCamera camera = config.Camera();
  const Trajectory gt = scene.MakeTrajectory(config);
  std::vector<RgbdFrame> frames;
  for (const StampedPose& p : gt) frames.push_back(scene.Render(camera, p.world_from_cam, 2));
  // Mean position error of the frames after the loop, in frame 0's world
  // (the VO's map starts at frame 0's camera with its measured scale, so no
  // alignment is fitted: drift shows in full).
  auto run = [&](const char* name, const VoConfig& c, VoStatistics* stats) {
    const bool loop_closure = c.loop_closure;
    VisualOdometry vo(camera, c);
    int closed_at = -1;
    for (size_t i = 0; i < frames.size(); ++i) {
      const TrackResult r =
          vo.Track(frames[i].rgb, gt[i].timestamp, i == 0 ? frames[0].depth : cv::Mat());
      if (r.loop_closed && closed_at < 0) {
        closed_at = static_cast<int>(i);
        EXPECT_LT(r.loop_onto_frame, 40);  // the orbit's start
      }
      if (!r.loop_closed) EXPECT_EQ(r.loop_onto_frame, -1);
    }
    *stats = vo.Statistics();
    // The loop's scale correction is published per keyframe (for dense maps
    // made from earlier landmarks); without a loop there is none.
    double most_rescaled = 0;
    for (const Keyframe& k : vo.Keyframes())
      most_rescaled = std::max(most_rescaled, std::abs(k.depth_scale - 1));
    if (loop_closure) {
      EXPECT_GT(most_rescaled, 0.002);  // 0.7 % measured
      EXPECT_LT(most_rescaled, 0.25);
    } else {
      EXPECT_EQ(most_rescaled, 0);
    }
    const Trajectory est = vo.TrajectoryEstimate();
    EXPECT_EQ(est.size(), gt.size());
    const Eigen::Isometry3d gt_from_vo = gt[0].world_from_cam * est[0].world_from_cam.inverse();
    double error = 0;
    int n = 0;
    for (size_t i = 345; i < est.size(); ++i, ++n) {
      error +=
          ((gt_from_vo * est[i].world_from_cam).translation() - gt[i].world_from_cam.translation())
              .norm();
    }
    error /= std::max(n, 1);
    std::printf("%s: loops %d (first at frame %d), lost %d, after the loop %.4f m off\n", name,
                stats->loop_closures, closed_at, stats->lost, error);
    return error;
  };
  VoConfig no_loops;
  no_loops.loop_closure = false;
  // Candidates by appearance only: no keyframe is near enough in the map's
  // poses, as after a drift of more than half the scene depth.
  VoConfig by_appearance;
  by_appearance.loop_max_distance_ratio = 1e-6;
  VoStatistics off_stats, on_stats, appearance_stats;
  const double off = run("no loop closing", no_loops, &off_stats);
  const double on = run("loop closing", VoConfig{}, &on_stats);
  const double appearance =
      run("loop closing by appearance only", by_appearance, &appearance_stats);
  EXPECT_EQ(off_stats.loop_closures, 0);
  for (const VoStatistics* s : {&on_stats, &appearance_stats}) {
    EXPECT_GE(s->loop_closures, 1);
    EXPECT_EQ(s->lost, 0);
    EXPECT_EQ(s->reinitializations, 1);
  }
  EXPECT_LT(on, 0.5 * off);
  EXPECT_LT(appearance, 0.5 * off);
}

TEST(VisualOdometry, UnitScaleWithoutDepth) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  for (size_t i = 0; i < 120; ++i) vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp);
  EXPECT_EQ(vo.Scale(), MapScale::kUnit);
  const Trajectory est = vo.TrajectoryEstimate();
  ASSERT_GE(est.size(), 100u);
  const TrajectoryErrors e =
      EvaluateTrajectory(Trajectory(seq.gt.begin(), seq.gt.begin() + 120), est);
  EXPECT_LE(e.ate_sim3_rmse, 0.02 * e.gt_path_length);
}

// Local BA on its own thread: results are applied when ready, tracking goes on.
TEST(VisualOdometry, BundleAdjustmentOnItsOwnThread) {
  const SynthSequence& seq = Sequence();
  VoConfig config = TestConfig();
  config.ba_thread = true;
  VisualOdometry vo(seq.camera, config);
  int lost = 0;
  for (size_t i = 0; i < 150; ++i) {
    lost += vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp,
                     i == 0 ? seq.frames[0].depth : cv::Mat())
                .status == TrackStatus::kLost;
  }
  EXPECT_EQ(lost, 0);
  const VoStatistics stats = vo.Statistics();
  EXPECT_GT(stats.median.ba_ms, 0);  // BA ran (on the other thread)
  const Trajectory est = vo.TrajectoryEstimate();
  ASSERT_TRUE(AllFinite(est));
  const TrajectoryErrors e =
      EvaluateTrajectory(Trajectory(seq.gt.begin(), seq.gt.begin() + 150), est);
  // BA results arrive a few frames late (and timing-dependent): looser than
  // on the tracking thread (measured ATE 1.0 %, scale 5 % over these 150 frames).
  EXPECT_LE(e.ate_sim3_rmse, 0.02 * e.gt_path_length);
  EXPECT_NEAR(e.sim3_scale, 1.0, 0.10);
}

// Black frames, one frame repeated 30 times and a textureless stretch: LOST or
// still OK, never NaN, and tracking continues afterwards.
TEST(VisualOdometry, BadInputRecovers) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  const cv::Mat black = cv::Mat::zeros(seq.camera.height(), seq.camera.width(), CV_8UC3);
  const cv::Mat gray(seq.camera.height(), seq.camera.width(), CV_8UC3, cv::Scalar(128, 128, 128));
  double t = 0;
  std::vector<TrackStatus> status;
  auto track = [&](const cv::Mat& image, const cv::Mat& depth = cv::Mat()) {
    t += 1.0 / 30;
    const TrackResult r = vo.Track(image, t, depth);
    EXPECT_TRUE(r.world_from_cam.matrix().allFinite());
    status.push_back(r.status);
  };
  for (int i = 0; i < 3; ++i) track(black);  // black before anything
  for (int i = 0; i < 60; ++i) track(seq.frames[i].rgb, i == 0 ? seq.frames[0].depth : cv::Mat());
  for (int i = 0; i < 30; ++i) track(seq.frames[59].rgb);  // a frozen camera
  const size_t after_repeat = status.size();
  for (int i = 60; i < 100; ++i) track(seq.frames[i].rgb);
  for (int i = 0; i < 10; ++i) track(black);
  for (int i = 100; i < 140; ++i) track(seq.frames[i].rgb);
  for (int i = 0; i < 10; ++i) track(gray);  // textureless
  const size_t before_tail = status.size();
  for (int i = 140; i < 200; ++i) track(seq.frames[i].rgb);

  for (int i = 0; i < 3; ++i) EXPECT_EQ(status[i], TrackStatus::kInitializing);
  // The repeated frame does not break tracking (zero motion is a valid motion).
  for (size_t i = after_repeat - 30; i < after_repeat; ++i)
    EXPECT_EQ(status[i], TrackStatus::kOk) << i;
  const VoStatistics stats = vo.Statistics();
  EXPECT_GE(stats.lost, 20);  // black + textureless frames
  int tail_ok = 0;
  for (size_t i = before_tail; i < status.size(); ++i) {
    tail_ok += status[i] == TrackStatus::kOk || status[i] == TrackStatus::kReinitialized;
  }
  EXPECT_GE(tail_ok, 40);
  const Trajectory est = vo.TrajectoryEstimate();
  EXPECT_TRUE(AllFinite(est));
  for (size_t i = 1; i < est.size(); ++i) EXPECT_GT(est[i].timestamp, est[i - 1].timestamp);
  // Lost frames are absent, not invented: poses = frames with a pose, plus at
  // most one per two-view (re)initialisation (its reference frame) and the
  // frames localised after it.
  EXPECT_EQ(stats.ok + stats.lost + stats.initializing + stats.reinitializations, stats.frames);
  const int with_pose = stats.ok + stats.reinitializations;
  EXPECT_GE(static_cast<int>(est.size()), with_pose);
  EXPECT_LE(static_cast<int>(est.size()), with_pose + stats.reinitializations + stats.backfilled);
}

// A stalling driver delivers the previous image again (kitchen_sequence: 47 of
// 500 frames). The repeat keeps the previous pose exactly and tracking goes on
// as accurately; skip_repeated_images = false tracks the repeat like any frame.
TEST(VisualOdometry, RepeatedImageKeepsThePreviousPose) {
  const SynthSequence& seq = Sequence();
  for (const bool skip : {true, false}) {
    SCOPED_TRACE(skip ? "skip_repeated_images" : "tracked");
    VoConfig config = TestConfig();
    config.skip_repeated_images = skip;
    VisualOdometry vo(seq.camera, config);
    Trajectory gt;
    double t = 0;
    Eigen::Isometry3d previous = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 150; ++i) {
      const int deliveries = i % 10 == 9 ? 2 : 1;  // every tenth image twice
      for (int k = 0; k < deliveries; ++k) {
        const TrackResult r =
            vo.Track(seq.frames[i].rgb, t, i == 0 ? seq.frames[0].depth : cv::Mat());
        ASSERT_TRUE(r.HasPose()) << "frame " << i;
        EXPECT_EQ(r.method == TrackMethod::kRepeated, skip && k == 1) << "frame " << i;
        if (skip && k == 1) EXPECT_EQ(r.world_from_cam.matrix(), previous.matrix()) << i;
        previous = r.world_from_cam;
        gt.push_back({t, seq.gt[i].world_from_cam});
        t += 1.0 / 30;
      }
    }
    const VoStatistics stats = vo.Statistics();
    EXPECT_EQ(stats.repeated, skip ? 15 : 0);
    EXPECT_EQ(stats.lost, 0);
    const Trajectory est = vo.TrajectoryEstimate();
    ASSERT_EQ(est.size(), gt.size());
    const TrajectoryErrors e = EvaluateTrajectory(gt, est);
    std::printf("%s: ATE %.2f %% of %.3f m\n", skip ? "skipped" : "tracked",
                100 * e.ate_sim3_rmse / e.gt_path_length, e.gt_path_length);
    EXPECT_LE(e.ate_sim3_rmse, 0.01 * e.gt_path_length);
  }
}

// random_seed reaches the RANSAC sampling: one seed gives one trajectory, bit
// for bit; another seed another trajectory, as accurate. (A seed that changed
// nothing would make a seed sweep measure nothing.)
TEST(VisualOdometry, RandomSeedChangesTheSamplingOnly) {
  const SynthSequence& seq = Sequence();
  auto run = [&](int seed) {
    VoConfig config = TestConfig();
    config.random_seed = seed;
    VisualOdometry vo(seq.camera, config);
    for (int i = 0; i < 100; ++i) {
      vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp, i == 0 ? seq.frames[0].depth : cv::Mat());
    }
    return vo.TrajectoryEstimate();
  };
  const Trajectory a = run(0), again = run(0), b = run(7);
  ASSERT_EQ(a.size(), 100u);
  ASSERT_EQ(b.size(), 100u);
  double same = 0, other = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    same = std::max(same, (a[i].world_from_cam.matrix() - again[i].world_from_cam.matrix()).norm());
    other = std::max(other, (a[i].world_from_cam.matrix() - b[i].world_from_cam.matrix()).norm());
  }
  EXPECT_EQ(same, 0);
  EXPECT_GT(other, 1e-9);
  const Trajectory gt(seq.gt.begin(), seq.gt.begin() + 100);
  for (const Trajectory* est : {&a, &b}) {
    const TrajectoryErrors e = EvaluateTrajectory(gt, *est);
    std::printf("seed %d: ATE %.2f %% of %.3f m\n", est == &a ? 0 : 7,
                100 * e.ate_sim3_rmse / e.gt_path_length, e.gt_path_length);
    EXPECT_LE(e.ate_sim3_rmse, 0.02 * e.gt_path_length);
  }
}

// GlobalBundleAdjust: one BA over every keyframe refines the older keyframes
// that local BA left behind; tracking goes on after it in the same map.
TEST(VisualOdometry, GlobalBundleAdjustRefinesAndTrackingGoesOn) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  const size_t half = 200;
  for (size_t i = 0; i < half; ++i)
    vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp, i == 0 ? seq.frames[0].depth : cv::Mat());
  const Trajectory gt_half(seq.gt.begin(), seq.gt.begin() + half);
  const TrajectoryErrors before = EvaluateTrajectory(gt_half, vo.TrajectoryEstimate());
  const std::vector<Keyframe> kf_before = vo.Keyframes();
  const double ms = vo.GlobalBundleAdjust();
  const TrajectoryErrors after = EvaluateTrajectory(gt_half, vo.TrajectoryEstimate());
  const std::vector<Keyframe> kf_after = vo.Keyframes();
  ASSERT_EQ(kf_before.size(), kf_after.size());
  double moved = 0;
  for (size_t k = 0; k < kf_after.size(); ++k)
    moved = std::max(moved, (kf_after[k].world_from_cam.translation() -
                             kf_before[k].world_from_cam.translation())
                                .norm());
  std::printf(
      "global BA %.0f ms over %zu keyframes: ATE %.2f -> %.2f mm, keyframes moved up to %.2f mm\n",
      ms, kf_after.size(), 1000 * before.ate_se3_rmse, 1000 * after.ate_se3_rmse, 1000 * moved);
  EXPECT_GT(ms, 0);
  EXPECT_GT(moved, 1e-5);                              // it changed the map
  EXPECT_LT(after.ate_se3_rmse, before.ate_se3_rmse);  // 11.41 -> 10.96 mm measured
  // The oldest keyframe holds the gauge.
  EXPECT_NEAR(kf_after.front().world_from_cam.translation().norm(),
              kf_before.front().world_from_cam.translation().norm(), 1e-9);
  for (size_t i = half; i < seq.frames.size(); ++i)
    vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp, cv::Mat());
  EXPECT_EQ(vo.Statistics().lost, 0);
  EXPECT_EQ(vo.Statistics().reinitializations, 1);
  const TrajectoryErrors all = EvaluateTrajectory(seq.gt, vo.TrajectoryEstimate());
  EXPECT_LE(all.ate_sim3_rmse, 0.01 * all.gt_path_length);
}

// The focal length check on the rendered room: about 1 with the true camera;
// with a focal length 7 % too short it asks for a longer one, and the map is
// left as it was.
TEST(VisualOdometry, FocalScaleEstimateFindsAWrongFocalLength) {
  const SynthSequence& seq = Sequence();
  const auto estimate = [&](double factor, std::vector<Keyframe>* before,
                            std::vector<Keyframe>* after) {
    const PinholeCamera& c = seq.camera;
    const PinholeCamera camera(factor * c.fx(), factor * c.fy(), c.cx(), c.cy(), c.width(),
                               c.height());
    VisualOdometry vo(camera, TestConfig());
    for (size_t i = 0; i < 150; ++i)
      vo.Track(seq.frames[i].rgb, seq.frames[i].timestamp,
               i == 0 ? seq.frames[0].depth : cv::Mat());
    vo.GlobalBundleAdjust();
    *before = vo.Keyframes();
    const double scale = vo.EstimateFocalScale();
    *after = vo.Keyframes();
    return scale;
  };
  std::vector<Keyframe> before, after;
  const double right = estimate(1.0, &before, &after);
  const double short_focal = estimate(0.93, &before, &after);
  std::printf("focal scale: %.4f with the true camera, %.4f with fx, fy x 0.93 (truth %.4f)\n",
              right, short_focal, 1 / 0.93);
  EXPECT_NEAR(right, 1.0, 0.01);
  EXPECT_GT(short_focal, 1.02);
  EXPECT_LT(short_focal, 1 / 0.93 + 0.02);
  ASSERT_EQ(before.size(), after.size());
  for (size_t k = 0; k < before.size(); ++k)
    EXPECT_TRUE(before[k].world_from_cam.isApprox(after[k].world_from_cam, 0)) << "keyframe " << k;
}

// epipolar_depth_margin (off by default): new landmarks are matched only where
// a point of the keyframe's landmark depths projects. Synthetic seed 1's room
// as `s2d synth --seed 1` renders it, RANSAC seed 2: read from its files, the
// whole line lost 78 frames at 9.2 % Sim(3) ATE and the segment none at 0.66 %
// (docs/results/vo.md). Rendered in memory (no PNG rounding) the whole line's run is
// another run, so only the segment's is checked: it must track the room.
TEST(VisualOdometry, EpipolarSegmentTracksSeedOnesRoom) {
  SynthConfig synth;
  synth.seed = 1;
  const SyntheticScene scene = SyntheticScene::Generate(synth, synth.seed);
  const PinholeCamera camera = synth.Camera();
  const Trajectory gt = scene.MakeTrajectory(synth);
  VoConfig config;
  config.random_seed = 2;
  config.epipolar_depth_margin = 3;
  VisualOdometry vo(camera, config);
  for (size_t i = 0; i < gt.size(); ++i) {
    const RgbdFrame frame = scene.Render(camera, gt[i].world_from_cam, 2);
    vo.Track(frame.rgb, gt[i].timestamp, i == 0 ? frame.depth : cv::Mat());
  }
  const TrajectoryErrors e = EvaluateTrajectory(gt, vo.TrajectoryEstimate());
  std::printf("lost %d, Sim(3) ATE %.2f %% of the path\n", vo.Statistics().lost,
              100 * e.ate_sim3_rmse / e.gt_path_length);
  EXPECT_EQ(vo.Statistics().lost, 0);
  EXPECT_EQ(e.matched_poses, gt.size());
  EXPECT_LE(e.ate_sim3_rmse, 0.01 * e.gt_path_length);  // 0.56 % measured
}

// A pure-rotation stretch (the camera pans 15 degrees in place and back): no
// new landmarks can be triangulated, tracking must survive or recover.
TEST(VisualOdometry, PureRotationStretch) {
  const SynthSequence& seq = Sequence();
  VisualOdometry vo(seq.camera, TestConfig());
  double t = 0;
  int ok_after = 0;
  auto track = [&](const cv::Mat& rgb, const cv::Mat& depth, bool count) {
    t += 1.0 / 30;
    const TrackResult r = vo.Track(rgb, t, depth);
    EXPECT_TRUE(r.world_from_cam.matrix().allFinite());
    if (count) ok_after += r.HasPose();
  };
  for (int i = 0; i < 80; ++i)
    track(seq.frames[i].rgb, i == 0 ? seq.frames[0].depth : cv::Mat(), false);
  const Eigen::Isometry3d pivot = seq.gt[79].world_from_cam;
  for (int k = 1; k <= 30; ++k) {
    const double yaw = (k <= 15 ? k : 30 - k) * M_PI / 180;  // out 15 degrees and back
    Eigen::Isometry3d pose = pivot;
    pose.linear() =
        pivot.linear() * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    track(seq.scene->Render(seq.camera, pose, 2).rgb, cv::Mat(), false);
  }
  for (int i = 80; i < 120; ++i) track(seq.frames[i].rgb, cv::Mat(), true);
  const VoStatistics stats = vo.Statistics();
  std::printf("pure rotation: frames %d ok %d lost %d reinit %d reloc %d, ok after %d/40\n",
              stats.frames, stats.ok, stats.lost, stats.reinitializations, stats.relocalizations,
              ok_after);
  EXPECT_GE(ok_after, 35);
  EXPECT_TRUE(AllFinite(vo.TrajectoryEstimate()));
}

TEST(VisualOdometry, RejectsWrongImageAndConfig) {
  const PinholeCamera camera = PinholeCamera::NyuColorUndistorted().Resized(320, 240);
  VisualOdometry vo(camera, VoConfig{});
  EXPECT_THROW(vo.Track(cv::Mat::zeros(100, 100, CV_8UC3), 0), Error);
  EXPECT_THROW(vo.Track(cv::Mat::zeros(240, 320, CV_32F), 0), Error);
  EXPECT_THROW(vo.Track(cv::Mat::zeros(240, 320, CV_8UC3), 0, cv::Mat::zeros(240, 320, CV_16U)),
               Error);
  VoConfig bad;
  bad.ba_fixed = bad.ba_window;
  EXPECT_THROW(bad.Check(), Error);
  bad = VoConfig{};
  bad.ratio_test = 1.5;
  try {
    bad.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ratio_test"), std::string::npos);
  }
  EXPECT_THROW(VisualOdometry(camera, bad), Error);
  bad = VoConfig{};
  bad.bucket_cols = 100000;  // was a std::bad_alloc in the first frame
  EXPECT_THROW(bad.Check(), Error);
  for (double ratio : {-0.01, 2.0, std::nan("")}) {
    bad = VoConfig{};
    bad.motion_prior_depth_ratio = ratio;
    EXPECT_THROW(bad.Check(), Error) << ratio;
  }
}

}  // namespace
}  // namespace s2d
