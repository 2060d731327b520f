#include "s2d/core/camera.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace s2d {
namespace {

TEST(PinholeCamera, ProjectUnprojectRoundTripWithNyuDistortion) {
  const PinholeCamera cam = PinholeCamera::NyuColor();
  for (double u = 10; u < 640; u += 97) {
    for (double v = 10; v < 480; v += 83) {
      const Eigen::Vector3d p = cam.Unproject({u, v}, 2.5);
      EXPECT_NEAR(p.z(), 2.5, 1e-12);
      const Eigen::Vector2d back = cam.Project(p);
      EXPECT_NEAR(back.x(), u, 1e-6);
      EXPECT_NEAR(back.y(), v, 1e-6);
    }
  }
}

TEST(PinholeCamera, DistortionMatchesOpenCv) {
  const PinholeCamera cam = PinholeCamera::NyuColor();
  std::vector<cv::Point3d> points = {{0.3, -0.2, 1.0}, {-0.5, 0.35, 1.2}, {0.01, 0.02, 3.0}};
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.KMat(),
                    cam.DistortionMat(), expected);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d px = cam.Project({points[i].x, points[i].y, points[i].z});
    EXPECT_NEAR(px.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(px.y(), expected[i].y, 1e-9);
  }
}

TEST(PinholeCamera, BehindCameraDoesNotProject) {
  const PinholeCamera cam(500, 500, 320, 240, 640, 480);
  Eigen::Vector2d px;
  EXPECT_FALSE(cam.Project({0, 0, -1}, &px));
  EXPECT_FALSE(cam.Project({0, 0, 0}, &px));
}

// NYU 640x480 -> resize 320x240 -> centre crop 304x228 (the paper's preprocessing):
// a point must land where the intrinsics of the transformed camera say, checked
// by rendering a dot and resizing / cropping the image with OpenCV.
TEST(PinholeCamera, ResizeAndCenterCropKeepIntrinsicsRight) {
  const PinholeCamera full = PinholeCamera::NyuColorUndistorted();
  const PinholeCamera half = full.Resized(320, 240);
  const PinholeCamera crop = half.CenterCropped(304, 228);
  EXPECT_DOUBLE_EQ(half.fx(), full.fx() / 2);
  EXPECT_DOUBLE_EQ(half.cx(), (full.cx() + 0.5) / 2 - 0.5);
  EXPECT_DOUBLE_EQ(crop.cx(), half.cx() - 8);
  EXPECT_DOUBLE_EQ(crop.cy(), half.cy() - 6);
  EXPECT_EQ(crop.width(), 304);
  EXPECT_EQ(crop.height(), 228);

  const Eigen::Vector3d points[] = {{0.4, -0.3, 2.0}, {-0.9, 0.6, 3.5}, {0.05, 0.1, 1.0}};
  for (const Eigen::Vector3d& p : points) {
    // A 4x4 block of full-resolution pixels around the projection, resized with
    // area averaging: its centroid in the small image is where the point went.
    const Eigen::Vector2d uv = full.Project(p);
    cv::Mat image(480, 640, CV_32F, cv::Scalar(0));
    const int u0 = static_cast<int>(std::round(uv.x() - 1.5));
    const int v0 = static_cast<int>(std::round(uv.y() - 1.5));
    image(cv::Rect(u0, v0, 4, 4)).setTo(1.0);
    const Eigen::Vector2d block_centre(u0 + 1.5, v0 + 1.5);
    cv::Mat small;
    cv::resize(image, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
    cv::Mat cropped = small(cv::Rect(8, 6, 304, 228));
    const cv::Moments m = cv::moments(cropped);
    const Eigen::Vector2d centroid(m.m10 / m.m00, m.m01 / m.m00);
    // Expected: where the crop camera projects the ray through the block centre.
    const Eigen::Vector3d ray = full.Unproject(block_centre, 1.0);
    const Eigen::Vector2d predicted = crop.Project(ray);
    EXPECT_NEAR(centroid.x(), predicted.x(), 1e-3);
    EXPECT_NEAR(centroid.y(), predicted.y(), 1e-3);
  }
}

TEST(PinholeCamera, UndistortImageMovesPixelsWhereUndistortPixelSays) {
  const PinholeCamera cam = PinholeCamera::NyuColor();
  cv::Mat image(480, 640, CV_8U, cv::Scalar(0));
  const Eigen::Vector2d distorted(80, 70);  // near a corner: strong distortion
  image(cv::Rect(79, 69, 3, 3)).setTo(255);
  const cv::Mat und = cam.UndistortImage(image);
  const cv::Moments m = cv::moments(und);
  const Eigen::Vector2d expected = cam.UndistortPixel(distorted);
  EXPECT_GT((expected - distorted).norm(), 3.0);  // the test would catch a no-op
  EXPECT_NEAR(m.m10 / m.m00, expected.x(), 0.5);
  EXPECT_NEAR(m.m01 / m.m00, expected.y(), 0.5);
}

}  // namespace
}  // namespace s2d
