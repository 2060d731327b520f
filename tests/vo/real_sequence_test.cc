// The VO on real handheld footage: kitchen_sequence (Kinect v1, 7-Scenes
// "redkitchen": blur, fast rotation), with the first frame's depth only, as
// `s2d vo` runs it.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>

#include "s2d/core/dataset.h"
#include "s2d/core/metrics.h"
#include "s2d/vo/depth_scale.h"
#include "s2d/vo/visual_odometry.h"
#include "testing/testing.h"

namespace s2d {
namespace {

struct KitchenRun {
  VoStatistics stats;
  TrajectoryErrors errors;
  MapDepthScale depth_scale;  // the map against the Kinect depth it was not given
  int lost = 0;
};

// Runs the VO over kitchen_sequence as `s2d vo` does (the first frame's depth
// only, unless `config` asks for every frame's): the frames `use` keeps (all
// when it is empty), in order; `on_frame` sees each frame's result.
KitchenRun RunKitchen(const PinholeCamera* camera, const std::function<bool(size_t)>& use = {},
                      const std::function<void(size_t, const TrackResult&)>& on_frame = {},
                      const VoConfig& config = {}) {
  const auto sequence = OpenSequence(testing::SharedData("kitchen_sequence"));
  EXPECT_EQ(sequence->size(), 500u);
  VisualOdometry vo(camera ? *camera : sequence->Camera(), config);
  Trajectory gt;
  KitchenRun run;
  for (size_t i = 0; i < sequence->size(); ++i) {
    if (use && !use(i)) continue;
    const RgbdFrame frame = sequence->Frame(i);
    const TrackResult r =
        vo.Track(frame.rgb, frame.timestamp, config.PassesDepthOf(i) ? frame.depth : cv::Mat());
    run.lost += r.status == TrackStatus::kLost;
    if (on_frame) on_frame(i, r);
    if (!frame.world_from_cam) {
      ADD_FAILURE() << "kitchen_sequence frame " << i << " has no ground-truth pose";
      return run;
    }
    gt.push_back({frame.timestamp, *frame.world_from_cam});
  }
  run.stats = vo.Statistics();
  run.errors = EvaluateTrajectory(gt, vo.TrajectoryEstimate());
  run.depth_scale = MeasureMapDepthScale(
      vo.Keyframes(), [&](int index) { return sequence->Frame(static_cast<size_t>(index)).depth; });
  std::printf(
      "kitchen, %zu frames: ok %d lost %d segments %d relocalisations %d (%d bridged), "
      "ATE Sim3 %.2f %% SE3 %.2f %% of %.3f m, Sim3 scale %.3f, map depth-scale spread "
      "%.2f %%\n",
      gt.size(), run.stats.ok, run.lost, run.stats.reinitializations, run.stats.relocalizations,
      run.stats.bridges, 100 * run.errors.ate_sim3_rmse / run.errors.gt_path_length,
      100 * run.errors.ate_se3_rmse / run.errors.gt_path_length, run.errors.gt_path_length,
      run.errors.sim3_scale, 100 * run.depth_scale.spread);
  return run;
}

TEST(VisualOdometryReal, KitchenFirst150FramesHoldOneMap) {
  const KitchenRun run = RunKitchen(nullptr, [](size_t i) { return i < 150; });
  EXPECT_EQ(run.lost, 0);
  EXPECT_EQ(run.stats.initializing, 0);
  EXPECT_EQ(run.stats.reinitializations, 1);  // one map segment
  EXPECT_EQ(run.errors.matched_poses, 150u);
  EXPECT_LE(run.errors.ate_sim3_rmse, 0.02 * run.errors.gt_path_length);
}

// RGB-D odometry (use_every_frame_depth): the keyframes' measured depth holds
// the map's scale in BA. Monocular, the same frames' map depth scale spreads
// 0.8 % (the whole walk 1.7 %, every keyframe within 10 % below); with depth
// every keyframe is within 1 % (measured spread 0.18 %).
TEST(VisualOdometryReal, KitchenWithEveryFramesDepthHoldsTheMapScale) {
  VoConfig config;
  config.use_every_frame_depth = true;
  const KitchenRun run = RunKitchen(
      nullptr, [](size_t i) { return i < 150; }, {}, config);
  EXPECT_EQ(run.lost, 0);
  EXPECT_EQ(run.stats.reinitializations, 1);
  // Measured 1.9 %, the monocular run 0.9 %: this sequence's colour images
  // and depth disagree with its poses (docs/results/vo.md).
  EXPECT_LE(run.errors.ate_sim3_rmse, 0.03 * run.errors.gt_path_length);
  EXPECT_GE(run.depth_scale.keyframes.size(), 10u);
  for (const KeyframeDepthScale& k : run.depth_scale.keyframes) {
    EXPECT_NEAR(k.ratio, 1.0, 0.01) << "keyframe at frame " << k.frame_index;
  }
}

// The whole walk with the sequence's own intrinsics file: the targets
// for tracking and trajectory error (the README's VO table).
TEST(VisualOdometryReal, KitchenWholeWalkHoldsOneMap) {
  const KitchenRun run = RunKitchen(nullptr);
  EXPECT_GE(run.stats.ok, 0.98 * 500);
  EXPECT_EQ(run.stats.initializing, 0);
  EXPECT_EQ(run.stats.reinitializations, 1);  // one map segment
  EXPECT_LE(run.errors.ate_sim3_rmse, 0.01 * run.errors.gt_path_length);
  EXPECT_LE(run.errors.ate_se3_rmse, 0.02 * run.errors.gt_path_length);
  // The map keeps frame 0's metric scale against the Kinect depth it never
  // saw (measured spread 3.4 %, every keyframe within 6 %).
  EXPECT_LE(run.depth_scale.spread, 0.05);
  EXPECT_GE(run.depth_scale.keyframes.size(), 40u);
  for (const KeyframeDepthScale& k : run.depth_scale.keyframes) {
    EXPECT_NEAR(k.ratio, 1.0, 0.1) << "keyframe at frame " << k.frame_index;
  }
}

// At 595 px the map runs thin in the bland, blurred stretch around frames
// 230-290 and neither the recent keyframes nor the old ones give a pose: the
// bridge from the newest keyframe carries the same map and scale on
// (without it 107 frames are lost, until relocalisation at an old place).
TEST(VisualOdometryReal, KitchenBridgesALossInTheSameMap) {
  const auto sequence = OpenSequence(testing::SharedData("kitchen_sequence"));
  const PinholeCamera c = sequence->Camera();
  const PinholeCamera camera(595, 595, c.cx(), c.cy(), c.width(), c.height());
  const KitchenRun run = RunKitchen(&camera);
  EXPECT_GE(run.stats.bridges, 1);
  EXPECT_LE(run.lost, 10);
  EXPECT_EQ(run.stats.reinitializations, 1);
  EXPECT_EQ(run.errors.matched_poses, 500u);
  EXPECT_LE(run.errors.ate_sim3_rmse, 0.02 * run.errors.gt_path_length);
}

// At 565 px (a focal-length error of 3.4 %) keyframes taken while the camera
// is nearly at rest in the bland stretch used to triangulate landmarks from
// pose noise, and the map's scale broke (depth-scale spread 15.5 %). A
// neighbour whose pair puts the shared landmarks off the map's depth is now
// skipped (triangulation_max_pair_scale_error).
TEST(VisualOdometryReal, KitchenKeepsItsScaleWithAWrongFocalLength) {
  const auto sequence = OpenSequence(testing::SharedData("kitchen_sequence"));
  const PinholeCamera c = sequence->Camera();
  const PinholeCamera camera(565, 565, c.cx(), c.cy(), c.width(), c.height());
  const KitchenRun run = RunKitchen(&camera);
  EXPECT_LE(run.lost, 10);
  EXPECT_EQ(run.stats.reinitializations, 1);
  EXPECT_LE(run.depth_scale.spread, 0.08);                                // measured 4.4 %
  EXPECT_LE(run.errors.ate_sim3_rmse, 0.02 * run.errors.gt_path_length);  // measured 1.1 %
}

// Carried back to the start: after frame 239 the walk jumps to frames
// 455-499, which see what frames 30-50 saw, 20 keyframes back. The relocaliser
// must search the map around the old keyframe it matched, not the newest
// keyframes' local map (which sees another part of the kitchen).
TEST(VisualOdometryReal, KitchenRelocalisesAtAnOldPlace) {
  int revisit_ok = 0;
  const KitchenRun run = RunKitchen(
      nullptr, [](size_t i) { return i < 240 || i >= 455; },
      [&](size_t i, const TrackResult& r) {
        revisit_ok += i >= 455 && r.status == TrackStatus::kOk;
      });
  std::printf("revisit frames 455-499: ok %d of 45\n", revisit_ok);
  EXPECT_EQ(run.stats.reinitializations, 1);  // one map segment
  EXPECT_GE(run.stats.relocalizations, 1);
  EXPECT_GE(revisit_ok, 40);
  // One alignment over both parts: a revisit placed in another frame or
  // scale would show as a large error.
  EXPECT_LE(run.errors.ate_sim3_rmse, 0.02 * run.errors.gt_path_length);
}

}  // namespace
}  // namespace s2d
