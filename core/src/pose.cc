#include "s2d/core/pose.h"

#include <fstream>
#include <iomanip>
#include <sstream>

#include <Eigen/SVD>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"

namespace s2d {

Eigen::Isometry3d PoseFromTq(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  pose.translation() = t;
  return pose;
}

Trajectory OffsetCameraTrajectory(const Trajectory& trajectory,
                                  const Eigen::Vector3d& camera_offset) {
  Trajectory moved = trajectory;
  for (StampedPose& pose : moved)
    pose.world_from_cam.translation() += pose.world_from_cam.linear() * camera_offset;
  return moved;
}

Trajectory ReadTumTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowFileError(path, "cannot open trajectory file");
  Trajectory trajectory;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream s(line);
    double v[8];
    for (double& x : v) {
      if (!(s >> x)) {
        ThrowFileError(path,
                       "expected 'timestamp tx ty tz qx qy qz qw', got '" + line + "'",
                       line_number);
      }
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-6)) ThrowFileError(path, "zero quaternion", line_number);
    trajectory.push_back({v[0], PoseFromTq({v[1], v[2], v[3]}, q)});
  }
  return trajectory;
}

void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory) {
  std::ostringstream s;
  s << "# timestamp tx ty tz qx qy qz qw (world_from_cam)\n";
  s << std::setprecision(9);
  for (const StampedPose& p : trajectory) {
    const Eigen::Quaterniond q(p.world_from_cam.rotation());
    const Eigen::Vector3d& t = p.world_from_cam.translation();
    s << std::fixed << std::setprecision(6) << p.timestamp << std::defaultfloat
      << std::setprecision(9) << " " << t.x() << " " << t.y() << " " << t.z() << " " << q.x()
      << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
  }
  AtomicWriteText(path, s.str());
}

Eigen::Isometry3d ReadMatrix4x4File(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowFileError(path, "cannot open pose file");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (!(in >> m(r, c))) ThrowFileError(path, "expected 16 numbers (a 4x4 matrix)");
    }
  }
  if (!m.allFinite()) ThrowFileError(path, "pose matrix has non-finite values");
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-6) {
    ThrowFileError(path, "last row of the pose matrix is not 0 0 0 1");
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(),
                                        Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (std::abs(svd.singularValues()(0) - 1) > 1e-3 ||
      std::abs(svd.singularValues()(2) - 1) > 1e-3) {
    ThrowFileError(path, "rotation block of the pose matrix is not a rotation");
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = svd.matrixU() * svd.matrixV().transpose();
  pose.translation() = m.topRightCorner<3, 1>();
  return pose;
}

}  // namespace s2d
