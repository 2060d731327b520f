#pragma once
// Test fixture shared by the training tests: VO keyframes of kitchen frames.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "s2d/core/dataset.h"
#include "s2d/core/file_util.h"
#include "s2d/vo/keyframes_file.h"
#include "testing/testing.h"

namespace s2d::testing {

// VO keyframes of num_frames kitchen frames from first_frame on, written as
// `s2d vo` writes them: 300 landmarks each on a grid of pixels with ground
// truth, at 1.25 times the true depth (a VO scale error) and seen from a
// made-up pose. Returns the file.
inline std::string WriteKitchenKeyframes(const std::string& dir, int first_frame, int num_frames) {
  const auto kitchen = OpenSequence(SharedData("kitchen_sequence"));
  const PinholeCamera camera = kitchen->Camera();
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  world_from_cam.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  world_from_cam.translation() = Eigen::Vector3d(0.5, -1, 2);
  std::vector<Keyframe> keyframes;
  for (int f = first_frame; f < first_frame + num_frames; ++f) {
    const cv::Mat depth = kitchen->Frame(f).depth;
    Keyframe k;
    k.frame_index = f;
    k.timestamp = f / 30.0;
    k.world_from_cam = world_from_cam;
    for (int v = 20; v < depth.rows && k.landmarks.size() < 300; v += 23) {
      for (int u = 15; u < depth.cols && k.landmarks.size() < 300; u += 29) {
        const float z = depth.at<float>(v, u);
        if (!(z > 0)) continue;
        LandmarkObservation o;
        o.landmark_id = static_cast<int64_t>(k.landmarks.size());
        o.pixel = Eigen::Vector2d(u, v);
        o.point_in_world = world_from_cam * camera.Unproject(o.pixel, 1.25 * z);
        k.landmarks.push_back(o);
      }
    }
    keyframes.push_back(k);
  }
  const std::string path = JoinPath(dir, "keyframes.txt");
  WriteKeyframesFile(path, keyframes);
  return path;
}

}  // namespace s2d::testing
