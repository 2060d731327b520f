#include "s2d/vo/keyframes_file.h"

#include <gtest/gtest.h>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "testing/testing.h"

namespace s2d {
namespace {

TEST(KeyframesFile, RoundTripKeepsPosesAndLandmarks) {
  std::vector<Keyframe> written(2);
  written[0].frame_index = 4;
  written[0].timestamp = 1305031102.175304;
  written[0].world_from_cam.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -1, 0.4).normalized()).matrix();
  written[0].world_from_cam.translation() = Eigen::Vector3d(1.5, -0.25, 3);
  LandmarkObservation o;
  o.landmark_id = 17;
  o.pixel = Eigen::Vector2d(320.25, 11.5);
  o.point_in_world = Eigen::Vector3d(0.1, -2, 4.5);
  written[0].landmarks = {o, o};
  written[0].landmarks[1].landmark_id = 18;
  written[1].frame_index = 9;  // a keyframe without landmarks
  const std::string path = JoinPath(testing::MakeTempDir(), "keyframes.txt");
  WriteKeyframesFile(path, written);
  const std::vector<Keyframe> read = ReadKeyframesFile(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].frame_index, 4);
  EXPECT_DOUBLE_EQ(read[0].timestamp, written[0].timestamp);
  EXPECT_LT((read[0].world_from_cam.matrix() - written[0].world_from_cam.matrix()).norm(), 1e-7);
  ASSERT_EQ(read[0].landmarks.size(), 2u);
  EXPECT_EQ(read[0].landmarks[1].landmark_id, 18);
  EXPECT_LT((read[0].landmarks[0].pixel - o.pixel).norm(), 1e-4);
  EXPECT_LT((read[0].landmarks[0].point_in_world - o.point_in_world).norm(), 1e-5);
  EXPECT_EQ(read[1].frame_index, 9);
  EXPECT_TRUE(read[1].landmarks.empty());
}

TEST(KeyframesFile, MalformedFilesNameTheFileAndLine) {
  const std::string dir = testing::MakeTempDir();
  const auto message = [&](const std::string& text) {
    const std::string path = JoinPath(dir, "keyframes.txt");
    AtomicWriteText(path, text);
    try {
      ReadKeyframesFile(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("# c\nKF 1 0.5 0 0 0 0 0 0 1 x\n").find("keyframes.txt:2:"), std::string::npos);
  EXPECT_NE(message("KF 1 0.5 0 0 0 0 0 0 2 0\n").find("unit quaternion"), std::string::npos);
  EXPECT_NE(message("KF 1 0.5 0 0 0 0 0 0 1 2\n3 1 2 0 0 1\n").find("truncated"),
            std::string::npos);
  EXPECT_NE(message("KF 1 0.5 0 0 0 0 0 0 1 1\n3 1 2 0 0\n").find(":2:"), std::string::npos);
  EXPECT_THROW(ReadKeyframesFile(JoinPath(dir, "missing.txt")), Error);
}

}  // namespace
}  // namespace s2d
