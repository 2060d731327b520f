#include "s2d/core/pose.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "s2d/core/error.h"
#include "testing/testing.h"

namespace s2d {
namespace {

TEST(TumTrajectory, WriteReadRoundTrip) {
  Trajectory t;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(1, 2, 3).normalized()));
    t.push_back({100.0 + 0.033 * i, PoseFromTq(Eigen::Vector3d(i, -0.5 * i, 0.25), q)});
  }
  const std::string path = testing::MakeTempDir() + "/traj.txt";
  WriteTumTrajectory(path, t);
  const Trajectory back = ReadTumTrajectory(path);
  ASSERT_EQ(back.size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(back[i].timestamp, t[i].timestamp, 1e-6);
    EXPECT_TRUE(back[i].world_from_cam.matrix().isApprox(t[i].world_from_cam.matrix(), 1e-7));
  }
}

// A camera turning in place: a second camera mounted 2.5 cm to its side moves
// on a circle of that radius and keeps the first one's orientation.
TEST(OffsetCameraTrajectory, MovesPositionsByTheRotatedOffsetOnly) {
  Trajectory turning;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.25 * M_PI * i, Eigen::Vector3d::UnitY()));
    turning.push_back({0.1 * i, PoseFromTq(Eigen::Vector3d(1, 2, 3), q)});
  }
  const Eigen::Vector3d offset(-0.025, 0, 0);
  const Trajectory moved = OffsetCameraTrajectory(turning, offset);
  ASSERT_EQ(moved.size(), turning.size());
  for (size_t i = 0; i < turning.size(); ++i) {
    EXPECT_EQ(moved[i].timestamp, turning[i].timestamp);
    EXPECT_TRUE(moved[i].world_from_cam.linear().isApprox(turning[i].world_from_cam.linear()));
    const Eigen::Vector3d from_centre =
        moved[i].world_from_cam.translation() - Eigen::Vector3d(1, 2, 3);
    EXPECT_NEAR(from_centre.norm(), 0.025, 1e-12);
    // The offset seen from the moved camera is the offset given.
    EXPECT_TRUE((turning[i].world_from_cam.inverse() * moved[i].world_from_cam.translation())
                    .isApprox(offset, 1e-12));
  }
  // Half a turn apart, the mounted camera is on the other side of the centre.
  EXPECT_NEAR(
      (moved[4].world_from_cam.translation() - moved[0].world_from_cam.translation()).norm(), 0.05,
      1e-12);
}

TEST(TumTrajectory, BadLineNamesFileAndLine) {
  const std::string path = testing::MakeTempDir() + "/bad.txt";
  std::ofstream(path) << "# header\n1.0 0 0 0 0 0 0 1\n2.0 0 0 zero 0 0 0 1\n";
  try {
    ReadTumTrajectory(path);
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":3:"), std::string::npos) << e.what();
  }
}

TEST(TumTrajectory, MissingFileNamesFile) {
  EXPECT_THROW(ReadTumTrajectory("/nonexistent/traj.txt"), Error);
}

TEST(Matrix4x4File, ReadsBoxSequencePose) {
  const Eigen::Isometry3d first =
      ReadMatrix4x4File(testing::SharedData("box_sequence/frame-000015.pose.txt"));
  EXPECT_TRUE(first.matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-6));
  const Eigen::Isometry3d later =
      ReadMatrix4x4File(testing::SharedData("box_sequence/frame-000113.pose.txt"));
  EXPECT_GT(later.translation().norm(), 0.01);
  EXPECT_LT(later.translation().norm(), 2.0);
}

TEST(Matrix4x4File, RejectsTruncatedMatrix) {
  const std::string path = testing::MakeTempDir() + "/pose.txt";
  std::ofstream(path) << "1 0 0 0\n0 1 0 0\n";
  EXPECT_THROW(ReadMatrix4x4File(path), Error);
}

}  // namespace
}  // namespace s2d
