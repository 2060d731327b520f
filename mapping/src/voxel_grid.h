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

// confidence (optional): each point's kf.confidence (1 where it has none).
PointCloud BackProject(const KeyframeDepth& kf, const MappingConfig& config, const RayTable& rays,
                       const Eigen::Isometry3d& world_from_cam,
                       std::vector<float>* confidence = nullptr);
// The depth of every pixel BackProject would map (others 0); *strided_count:
// how many of them lie on the pixel_stride grid (the points BackProject gives).
cv::Mat MappableDepth(const KeyframeDepth& kf, const MappingConfig& config, size_t* strided_count);

// Running average per voxel. An open-addressing table over a dense voxel array:
// std::unordered_map's node per voxel (allocation, rehashing, pointer chasing)
// was most of the mapping time per keyframe. Cloud() and Weights() list voxels
// in insertion order.
class VoxelGrid {
 public:
  explicit VoxelGrid(double voxel_size_m) : inv_size_(static_cast<float>(1.0 / voxel_size_m)) {}
  // value: any per-point number averaged with the same weights (Values()).
  void Add(const Eigen::Vector3f& p, const cv::Vec3b& c, float weight, float value = 0);
  PointCloud Cloud(double min_weight) const;
  std::vector<float> Weights() const;
  std::vector<float> Values() const;  // the weighted mean value per voxel, same order
  size_t size() const { return voxels_.size(); }
  void Clear();
  void Reserve(size_t voxels);

 private:
  struct Voxel {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d color_sum = Eigen::Vector3d::Zero();
    double weight = 0;
    double value_sum = 0;
  };
  static constexpr int64_t kEmpty = -1;  // keys are >= 0
  int64_t Key(const Eigen::Vector3f& p) const;
  Voxel& Find(int64_t key);  // inserts an empty voxel for a new key
  void Rehash(size_t num_slots);
  float inv_size_;
  std::vector<Voxel> voxels_;
  std::vector<int64_t> slot_keys_;     // kEmpty or a key; size a power of two
  std::vector<uint32_t> slot_voxels_;  // index into voxels_
  std::vector<int64_t> keys_of_voxels_;  // key of voxels_[i], for rehashing
  int shift_ = 64;                     // 64 - log2(slots)
};

}  // namespace s2d::internal
