#pragma once
// Poses are Eigen::Isometry3d named by their frames: world_from_cam maps a point
// in the camera frame to the world frame (TUM's camera-to-world convention).
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace s2d {

struct StampedPose {
  double timestamp = 0;  // seconds
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
};
using Trajectory = std::vector<StampedPose>;

// TUM format: "timestamp tx ty tz qx qy qz qw" per line, '#' comments.
// Throws s2d::Error naming the file and line on a bad line.
Trajectory ReadTumTrajectory(const std::string& path);
// Written atomically (temporary file + rename).
void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory);

// The trajectory of a second camera rigidly mounted at `camera_offset`
// (metres, in each pose's camera frame): positions move by R * offset,
// orientations and timestamps stay. E.g. ground truth given for a Kinect's
// depth camera, brought to its colour camera (about 2.5 cm along x), which is
// the one a monocular VO tracks.
Trajectory OffsetCameraTrajectory(const Trajectory& trajectory,
                                  const Eigen::Vector3d& camera_offset);

// Parses a 4x4 row-major matrix (whitespace separated) into an isometry; the
// rotation block is re-orthonormalised. Throws naming `path` on failure.
Eigen::Isometry3d ReadMatrix4x4File(const std::string& path);

// Builds a pose from translation + quaternion (qx qy qz qw, normalised here).
Eigen::Isometry3d PoseFromTq(const Eigen::Vector3d& t, const Eigen::Quaterniond& q);

}  // namespace s2d
