#pragma once
// Internal: a Sim(3) pose graph over keyframes (Ceres), for loop closure.
// Only Eigen types cross this header, like geometry.h.
#include <Eigen/Geometry>
#include <vector>

namespace s2d::vo {

// x_to = scale * rotation * x_from + translation.
struct Sim3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1;

  static Sim3 FromIsometry(const Eigen::Isometry3d& pose, double scale = 1);
  Sim3 operator*(const Sim3& other) const;
  Sim3 Inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const;
  // The rigid part: rotation and translation, scale dropped.
  Eigen::Isometry3d Isometry() const;
};

// Measured: world_from_cam[i]^-1 * world_from_cam[j], the pose of j in i's frame.
struct PoseGraphEdge {
  int i = 0, j = 0;
  Sim3 j_in_i;
  double weight = 1;  // residual factor: 1 / the measurement's sigma, relative to the others
};

struct PoseGraph {
  std::vector<Sim3> world_from_cam;  // one per node
  std::vector<char> fixed;           // held constant (the gauge)
  std::vector<PoseGraphEdge> edges;
  // A translation error of this many map units costs as much as one radian
  // of rotation error or a log-scale error of 1 (the scene's depth: an angle).
  double translation_unit = 1;
};

struct PoseGraphSummary {
  bool usable = false;
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
};

// Least squares over the free nodes' Sim(3): per edge, the rotation angle,
// translation and log scale of measured^-1 * estimated.
PoseGraphSummary OptimizePoseGraph(int max_iterations, PoseGraph* graph);

}  // namespace s2d::vo
