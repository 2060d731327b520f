// The VO on real handheld footage: the first 150 frames of kitchen_sequence
// (Kinect v1, 7-Scenes "redkitchen": blur, fast rotation), with the sequence's
// own intrinsics file and the first frame's depth only, as `s2d vo` runs it.
#include <gtest/gtest.h>

#include <cstdio>

#include "s2d/core/dataset.h"
#include "s2d/core/metrics.h"
#include "s2d/vo/visual_odometry.h"
#include "testing/testing.h"

namespace s2d {
namespace {

TEST(VisualOdometryReal, KitchenFirst150FramesHoldOneMap) {
  const auto sequence = OpenSequence(testing::SharedData("kitchen_sequence"));
  ASSERT_GE(sequence->size(), 150u);
  VisualOdometry vo(sequence->Camera(), VoConfig{});
  Trajectory gt;
  int lost = 0;
  for (size_t i = 0; i < 150; ++i) {
    const RgbdFrame frame = sequence->Frame(i);
    const TrackResult r = vo.Track(frame.rgb, frame.timestamp, i == 0 ? frame.depth : cv::Mat());
    lost += r.status == TrackStatus::kLost;
    ASSERT_TRUE(frame.world_from_cam.has_value());
    gt.push_back({frame.timestamp, *frame.world_from_cam});
  }
  const VoStatistics stats = vo.Statistics();
  const TrajectoryErrors e = EvaluateTrajectory(gt, vo.TrajectoryEstimate());
  std::printf("kitchen 150: ok %d lost %d segments %d, ATE Sim3 %.4f m = %.2f %% of %.3f m\n",
              stats.ok, stats.lost, stats.reinitializations, e.ate_sim3_rmse,
              100 * e.ate_sim3_rmse / e.gt_path_length, e.gt_path_length);
  EXPECT_EQ(lost, 0);
  EXPECT_EQ(stats.initializing, 0);
  EXPECT_EQ(stats.reinitializations, 1);  // one map segment
  EXPECT_EQ(e.matched_poses, 150u);
  EXPECT_LE(e.ate_sim3_rmse, 0.02 * e.gt_path_length);
}

}  // namespace
}  // namespace s2d
