// MeasureMapDepthScale on hand-made keyframes with known answers.
#include "s2d/vo/depth_scale.h"

#include <gtest/gtest.h>

#include "s2d/core/error.h"

namespace s2d {
namespace {

constexpr double kF = 500, kCx = 320, kCy = 240;

// A keyframe at the identity pose observing a grid of points at depth z_map,
// each at the pixel it projects to.
Keyframe GridKeyframe(int frame_index, double z_map) {
  Keyframe kf;
  kf.frame_index = frame_index;
  int id = 0;
  for (int v = 60; v < 420; v += 40) {
    for (int u = 60; u < 580; u += 40) {
      LandmarkObservation o;
      o.landmark_id = id++;
      o.pixel = Eigen::Vector2d(u, v);
      o.point_in_world = Eigen::Vector3d((u - kCx) / kF * z_map, (v - kCy) / kF * z_map, z_map);
      kf.landmarks.push_back(o);
    }
  }
  return kf;
}

TEST(MapDepthScale, RatioOfMeasuredToMapDepthPerWindow) {
  const cv::Mat plane(480, 640, CV_32F, cv::Scalar(2.0f));
  // Frames 0 and 50: the map at half the true depth; frame 150: at the true depth.
  const std::vector<Keyframe> kfs = {GridKeyframe(0, 1.0), GridKeyframe(50, 1.0),
                                     GridKeyframe(150, 2.0), GridKeyframe(250, 2.0)};
  const MapDepthScale d = MeasureMapDepthScale(kfs, [&](int index) {
    return index == 250 ? cv::Mat() : plane;  // frame 250 has no depth: skipped
  });
  ASSERT_EQ(d.keyframes.size(), 3u);
  EXPECT_NEAR(d.keyframes[0].ratio, 2.0, 1e-6);
  EXPECT_NEAR(d.keyframes[2].ratio, 1.0, 1e-6);
  EXPECT_EQ(d.keyframes[0].samples, static_cast<int>(kfs[0].landmarks.size()));
  ASSERT_EQ(d.window_ratios.size(), 2u);
  EXPECT_NEAR(d.window_ratios[0], 2.0, 1e-6);
  EXPECT_NEAR(d.window_ratios[1], 1.0, 1e-6);
  EXPECT_NEAR(d.spread, (2.0 - 1.0) / 1.5, 1e-6);
}

// Keypoints on a depth edge read two surfaces: they are left out, and a
// keyframe with too few usable samples gives no ratio at all.
TEST(MapDepthScale, DepthEdgesAndHolesAreLeftOut) {
  // Stripes 40 px wide whose edges run through every observed column.
  cv::Mat edges(480, 640, CV_32F);
  for (int x = 0; x < 640; ++x)
    edges.col(x).setTo(cv::Scalar(((x + 20) / 40) % 2 ? 3.0f : 1.0f));
  const Keyframe kf = GridKeyframe(0, 1.0);
  const MapDepthScale on_edges = MeasureMapDepthScale({kf}, [&](int) { return edges; });
  EXPECT_TRUE(on_edges.keyframes.empty());
  EXPECT_EQ(on_edges.spread, 0);

  const cv::Mat holes(480, 640, CV_32F, cv::Scalar(0.0f));
  EXPECT_TRUE(MeasureMapDepthScale({kf}, [&](int) { return holes; }).keyframes.empty());

  const cv::Mat millimetres(480, 640, CV_16U, cv::Scalar(2000));
  EXPECT_THROW(MeasureMapDepthScale({kf}, [&](int) { return millimetres; }), Error);
  EXPECT_THROW(MeasureMapDepthScale({kf}, [&](int) { return holes; }, 0), Error);
}

}  // namespace
}  // namespace s2d
