#include "s2d/vo/keyframes_file.h"

#include <fstream>
#include <iomanip>
#include <sstream>

#include <Eigen/Geometry>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"

namespace s2d {

void WriteKeyframesFile(const std::string& path, const std::vector<Keyframe>& keyframes) {
  std::ostringstream s;
  s << "# s2d vo keyframes\n"
       "# KF <frame_index> <timestamp> tx ty tz qx qy qz qw <n>   (world_from_cam)\n"
       "# then n lines: <landmark_id> <u> <v> <x> <y> <z>   (raw pixel, point in world, m)\n";
  for (const Keyframe& k : keyframes) {
    const Eigen::Quaterniond q(k.world_from_cam.rotation());
    const Eigen::Vector3d t = k.world_from_cam.translation();
    s << "KF " << k.frame_index << " " << std::setprecision(17) << k.timestamp << " "
      << std::setprecision(9) << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " "
      << q.y() << " " << q.z() << " " << q.w() << " " << k.landmarks.size() << "\n";
    for (const LandmarkObservation& o : k.landmarks) {
      s << o.landmark_id << " " << std::setprecision(7) << o.pixel.x() << " " << o.pixel.y() << " "
        << o.point_in_world.x() << " " << o.point_in_world.y() << " " << o.point_in_world.z()
        << "\n";
    }
  }
  AtomicWriteText(path, s.str());
}

std::vector<Keyframe> ReadKeyframesFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the keyframes file");
  std::vector<Keyframe> keyframes;
  std::string line;
  int line_number = 0;
  size_t landmarks_left = 0;
  const auto fail = [&](const std::string& why) {
    throw Error(path + ":" + std::to_string(line_number) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    if (landmarks_left == 0) {
      std::string tag;
      Keyframe k;
      double tx, ty, tz, qx, qy, qz, qw;
      size_t n = 0;
      if (!(fields >> tag >> k.frame_index >> k.timestamp >> tx >> ty >> tz >> qx >> qy >> qz >>
            qw >> n) ||
          tag != "KF" || k.frame_index < 0)
        fail("expected 'KF <frame_index> <timestamp> tx ty tz qx qy qz qw <n>'");
      const Eigen::Quaterniond q(qw, qx, qy, qz);
      if (!(std::abs(q.norm() - 1) < 1e-3)) fail("the quaternion is not a unit quaternion");
      k.world_from_cam = Eigen::Isometry3d::Identity();
      k.world_from_cam.linear() = q.normalized().toRotationMatrix();
      k.world_from_cam.translation() = Eigen::Vector3d(tx, ty, tz);
      k.landmarks.reserve(n);
      keyframes.push_back(std::move(k));
      landmarks_left = n;
      continue;
    }
    LandmarkObservation o;
    if (!(fields >> o.landmark_id >> o.pixel.x() >> o.pixel.y() >> o.point_in_world.x() >>
          o.point_in_world.y() >> o.point_in_world.z()))
      fail("expected '<landmark_id> <u> <v> <x> <y> <z>'");
    keyframes.back().landmarks.push_back(o);
    --landmarks_left;
  }
  if (landmarks_left > 0)
    throw Error(path + ": ends " + std::to_string(landmarks_left) +
                " landmark lines short of its last keyframe (truncated?)");
  return keyframes;
}

}  // namespace s2d
