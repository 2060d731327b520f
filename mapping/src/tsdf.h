#pragma once
// Internal: the voxel-hashed truncated signed distance field behind DenseMap's
// "tsdf" fusion. Voxels live in blocks of 8^3 so that one hash lookup serves 512
// voxels; only blocks near a measured surface exist.
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/camera.h"
#include "s2d/mapping/dense_map.h"

namespace s2d::internal {

class RayTable;  // voxel_grid.h

struct TsdfOptions {
  float voxel_size = 0.02f;    // metres
  float truncation = 0.08f;    // metres
  float tolerance = 0.04f;     // |sdf| within which a keyframe counts as observing a voxel
  int min_keyframes = 2;       // observations a mesh cube's 8 corners all need
};

class TsdfVolume {
 public:
  static constexpr int kBlock = 8;  // voxels per block edge

  explicit TsdfVolume(const TsdfOptions& options) : options_(options) {}

  // depth: CV_32F metres, 0 = not measured (already masked: trusted, in range,
  // off depth edges); allocation walks every stride-th pixel, the update projects
  // each voxel into the full image. weight: CV_32F per-pixel weights or empty (1).
  // rgb: CV_8UC3 or empty (grey). rays: the camera's (DenseMap caches one per
  // camera, so a distorted camera is not undistorted anew for each keyframe).
  void Integrate(const PinholeCamera& camera, const RayTable& rays,
                 const Eigen::Isometry3d& world_from_cam, const cv::Mat& depth, const cv::Mat& rgb,
                 const cv::Mat& weight, int stride);
  void Clear();
  TriangleMesh ExtractMesh() const;
  size_t NumBlocks() const { return blocks_.size(); }
  // Voxels with a weight (observed at least once).
  size_t NumObservedVoxels() const;
  // The signed distance at a voxel centre (for tests): false where unobserved.
  bool Sample(const Eigen::Vector3f& point, float* sdf_m, int* keyframes = nullptr) const;

 private:
  struct Voxel {
    float tsdf = 0;     // signed distance / truncation, in [-1, 1]
    float weight = 0;
    float r = 0, g = 0, b = 0;  // running mean colour
    float color_weight = 0;
    uint32_t last_integration = 0;
    uint16_t keyframes = 0;  // integrations that measured it within tolerance
  };
  struct Block {
    Voxel voxels[kBlock * kBlock * kBlock];
  };
  static int64_t PackBlock(const Eigen::Vector3i& b);
  const Voxel* FindVoxel(const Eigen::Vector3i& voxel) const;

  TsdfOptions options_;
  std::unordered_map<int64_t, std::unique_ptr<Block>> blocks_;
  uint32_t integrations_ = 0;
};

}  // namespace s2d::internal
