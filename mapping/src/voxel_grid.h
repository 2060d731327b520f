#pragma once
// Internal: per-pixel ray table and the running-average voxel grid behind DenseMap.
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/camera.h"
#include "s2d/mapping/dense_map.h"

namespace s2d::internal {

class RayTable {
 public:
  explicit RayTable(const PinholeCamera& camera);
  // (x/z, y/z) of the ray through pixel (u, v), distortion removed.
  Eigen::Vector2f Ray(int u, int v) const;

 private:
  PinholeCamera camera_;
  std::vector<Eigen::Vector2f> table_;  // empty without distortion
};

PointCloud BackProject(const KeyframeDepth& kf, const MappingConfig& config, const RayTable& rays,
                       const Eigen::Isometry3d& world_from_cam);

class VoxelGrid {
 public:
  explicit VoxelGrid(double voxel_size_m) : inv_size_(static_cast<float>(1.0 / voxel_size_m)) {}
  void Add(const Eigen::Vector3f& p, const cv::Vec3b& c, float weight);
  PointCloud Cloud(double min_weight) const;
  std::vector<float> Weights() const;
  size_t size() const { return voxels_.size(); }
  void Clear() { voxels_.clear(); }

 private:
  struct Voxel {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d color_sum = Eigen::Vector3d::Zero();
    double weight = 0;
  };
  int64_t Key(const Eigen::Vector3f& p) const;
  float inv_size_;
  std::unordered_map<int64_t, Voxel> voxels_;
};

}  // namespace s2d::internal
