#pragma once
// Dense maps from densified keyframes (the paper's "dense map from VO features"):
// back-project the trusted pixels of each keyframe's dense depth with its pose,
// fuse them along the trajectory in a voxel grid (running average of position and
// colour per voxel, so memory grows with the mapped volume, not the frame count),
// optionally drop statistical outliers, and export PLY. PCL stays in mapping/src.
//
// Embedding it (keyframes from any SLAM system):
//   s2d::DenseMap map(s2d::MappingConfig{});
//   map.AddKeyframe(id, {camera, world_from_cam, rgb, dense_depth, trusted_mask});
//   ...
//   map.UpdatePoses(refined_poses);   // optional: re-stitch after BA / loop closure
//   s2d::WritePly("map.ply", map.Cloud());
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/camera.h"

namespace s2d {

struct MappingConfig {
  // "points": per-voxel running average of the back-projected points (each
  // keyframe's errors enter the map as they are); "tsdf": truncated signed
  // distance fusion (voxel-hashed, confidence-weighted; KinectFusion-style), which
  // averages the keyframes' depth along the viewing rays, keeps a surface only
  // where min_keyframes keyframes agree and also gives a mesh (marching cubes).
  std::string fusion = "points";
  double voxel_size_m = 0.02;     // fusion voxel edge, metres (0: no fusion, keep every point; else in [0.001, 10];
                                  // tsdf needs > 0)
  double min_depth_m = 0.1;       // depths outside [min, max] are not mapped, metres
  double max_depth_m = 10.0;      // metres
  int pixel_stride = 2;           // back-project every n-th pixel in x and y (1 = all)
  // Flying pixels: a pixel whose depth differs from one of its 4 neighbours by
  // more than this fraction of its own depth lies on a depth edge, where the
  // densifiers blend foreground and background; it is not mapped (0 = off).
  double max_depth_step = 0.0;
  // Ramps: a densifier often smooths a depth edge over several pixels, each
  // step under max_depth_step, and the pixels between lie in mid-air. A pixel
  // whose depth differs from that of the pixel depth_ramp_reach_px away in x or
  // y by more than max_depth_ramp of its own is not mapped either (0 = off).
  // A surface seen at a grazing angle must stay under the ramp to be kept.
  int depth_ramp_reach_px = 0;
  double max_depth_ramp = 0.1;
  int min_voxel_points = 1;       // voxels with fewer fused points are left out of Cloud()
  // Visibility checks (points fusion; need keep_keyframe_clouds). Each judges
  // every keyframe's own points, and Cloud() fuses the points all keep.
  // Free space: a point in front of the depth another keyframe maps along the
  // same ray, by more than free_space_tolerance of that depth and more than
  // free_space_min_margin_m, lies in space that keyframe sees through, so one
  // of the two predictions is wrong. Left out: points that
  // free_space_max_violations keyframes see through (0 = off; `s2d densemap`
  // uses 5). One keyframe that predicts too far must not outvote the true
  // surface, hence several.
  int free_space_max_violations = 0;
  double free_space_tolerance = 0.1;      // of the depth seen past
  double free_space_min_margin_m = 0.15;  // metres: close range needs more than 10 %
  // Occlusion, the other way round: a keyframe's point behind the surface
  // that occluded_max_violations other keyframes map in front of it along the
  // keyframe's own ray (same tolerance and margin) was predicted too far: its
  // ray passes through a surface they agree on. Only points that pass the
  // free-space check count as that surface. A surface really hidden behind
  // another is seen through a gap, where the others map nothing (0 = off;
  // `s2d densemap` uses 3).
  // Cost per Cloud() call: keyframe points x keyframes, on OpenCV's threads
  // (kitchen_sequence, 53 keyframes, 2 cores: about 0.5 s for both).
  int occluded_max_violations = 0;
  // Redundancy: where keyframes overlap, the least confident copy of a place
  // goes. A point whose confidence (KeyframeDepth::confidence) is below this
  // is left out where a point of another keyframe that the two checks above
  // keep, at least this confident and more confident than it, lies in the
  // same 4x4-pixel cell of that keyframe's view, unless that keyframe's
  // surface there lies in front of the point (same tolerance and margin).
  // Places only one keyframe maps keep their points, whatever the confidence
  // (0 = off; `s2d densemap` uses 0.25).
  double redundant_below_confidence = 0;
  bool keep_keyframe_clouds = true;  // keep per-keyframe clouds (camera frame, voxelised) so
                                     // UpdatePoses() can re-stitch with refined poses
  bool remove_outliers = false;   // statistical outlier removal in Cloud() (PCL)
  int outlier_neighbors = 16;     // k of the outlier filter (neighbours per point)
  double outlier_std_ratio = 2.0; // drop points whose mean k-NN distance > mean + ratio * std
  // Points fusion: also fuse every keyframe into a TSDF (the tsdf fields
  // below), so that Mesh() gives a surface beside the points map; fusion tsdf
  // always has one. Costs a TSDF integration per keyframe and, with
  // keep_keyframe_clouds, each keyframe's depth image kept for re-fusion.
  bool mesh = false;
  // ---- tsdf fusion (and the mesh of points fusion) ----
  // Signed distance band around each depth, metres (>= voxel): keyframes whose
  // depths differ by less than this are averaged (kitchen_sequence, cnn, GT
  // poses and GT landmark depth: 0.15 gave a map median of 1.1 cm, 0.3 2.1 cm).
  double truncation_m = 0.15;
  // Multi-view consistency: a surface is kept only where at least this many
  // keyframes measured it within consistency_tolerance_m (1 = off).
  int min_keyframes = 2;
  double consistency_tolerance_m = 0.075;  // metres (<= truncation_m)

  template <class V>
  void VisitFields(V& v) {
    v("fusion", fusion);
    v("voxel_size_m", voxel_size_m);
    v("min_depth_m", min_depth_m);
    v("max_depth_m", max_depth_m);
    v("pixel_stride", pixel_stride);
    v("max_depth_step", max_depth_step);
    v("depth_ramp_reach_px", depth_ramp_reach_px);
    v("max_depth_ramp", max_depth_ramp);
    v("min_voxel_points", min_voxel_points);
    v("free_space_max_violations", free_space_max_violations);
    v("free_space_tolerance", free_space_tolerance);
    v("free_space_min_margin_m", free_space_min_margin_m);
    v("occluded_max_violations", occluded_max_violations);
    v("redundant_below_confidence", redundant_below_confidence);
    v("keep_keyframe_clouds", keep_keyframe_clouds);
    v("mesh", mesh);
    v("remove_outliers", remove_outliers);
    v("outlier_neighbors", outlier_neighbors);
    v("outlier_std_ratio", outlier_std_ratio);
    v("truncation_m", truncation_m);
    v("min_keyframes", min_keyframes);
    v("consistency_tolerance_m", consistency_tolerance_m);
  }
  bool AnyVisibilityCheck() const {
    return free_space_max_violations > 0 || occluded_max_violations > 0 ||
           redundant_below_confidence > 0;
  }
  void Check() const;  // throws s2d::Error naming the bad field and value
};

// A coloured point cloud; colors (RGB) and normals are either empty or the size of points.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;  // metres
  std::vector<cv::Vec3b> colors;        // R, G, B
  std::vector<Eigen::Vector3f> normals;  // unit, optional

  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool HasColors() const { return !colors.empty(); }
  bool HasNormals() const { return !normals.empty(); }
  void Append(const PointCloud& other);  // keeps colours/normals only if both have them
};

// A triangle mesh; colors (RGB) is either empty or the size of vertices.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;   // metres
  std::vector<cv::Vec3b> colors;           // R, G, B
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside

  bool empty() const { return triangles.empty(); }
};

// One densified keyframe, as mapping needs it.
struct KeyframeDepth {
  PinholeCamera camera;             // intrinsics of rgb/depth (distortion honoured)
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  cv::Mat rgb;      // CV_8UC3 RGB (optional: empty -> grey points)
  cv::Mat depth;    // CV_32F metres, 0 = none
  cv::Mat trusted;  // CV_8U, non-zero = trusted; empty = every pixel with depth is trusted
  // CV_32F in [0, 1], the densifier's per-pixel confidence: what the
  // redundancy check of points fusion compares, and the pixel's weight in
  // TSDF fusion unless tsdf_weight is given (empty = 1 everywhere).
  cv::Mat confidence;
  // CV_32F >= 0, the pixel's weight in TSDF fusion (empty = confidence). With
  // DenseMapper: DensePrediction::sample_confidence, which makes a better
  // mesh than the confidence that also counts the disagreement between fills.
  cv::Mat tsdf_weight;
  // Multiplies depth: how much the map's scale at this keyframe changed since
  // the depth was made (a monocular map's loop closure rescales it; 1 = none).
  // UpdatePoses may set it anew.
  double depth_scale = 1;
};

// Back-projects the trusted pixels of `keyframe` (every config.pixel_stride-th
// pixel, depth within [min_depth_m, max_depth_m]) into the world frame, with colour.
// Throws s2d::Error on mismatched sizes or types.
PointCloud BackProjectTrusted(const KeyframeDepth& keyframe, const MappingConfig& config);

class DenseMap {
 public:
  explicit DenseMap(const MappingConfig& config = {});
  ~DenseMap();
  DenseMap(DenseMap&&) noexcept;
  DenseMap& operator=(DenseMap&&) noexcept;

  // Back-projects and fuses one keyframe; returns the number of points it gave.
  // Re-adding an id replaces that keyframe's contribution only when
  // keep_keyframe_clouds is on (then the map is re-fused).
  size_t AddKeyframe(int64_t keyframe_id, const KeyframeDepth& keyframe);
  // Re-stitches the map with new poses for the given keyframes (others keep
  // theirs) and, optionally, new depth scales (KeyframeDepth::depth_scale, by
  // id: relative to the depth as added, replacing the earlier one). Needs
  // keep_keyframe_clouds; throws s2d::Error otherwise or on a scale <= 0.
  void UpdatePoses(const std::map<int64_t, Eigen::Isometry3d>& world_from_cam,
                   const std::map<int64_t, double>& depth_scale = {});

  // The fused cloud, after the optional outlier removal. points: one point per
  // voxel (mean position and colour); tsdf: the mesh's vertices.
  PointCloud Cloud() const;
  // The surface by marching cubes, coloured (fusion tsdf, or points fusion
  // with config.mesh); empty otherwise.
  TriangleMesh Mesh() const;
  size_t NumVoxels() const;
  size_t NumKeyframes() const;
  size_t NumInputPoints() const;  // points back-projected so far
  const MappingConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Statistical outlier removal (PCL): drops points whose mean distance to their k
// nearest neighbours exceeds the global mean by std_ratio standard deviations.
PointCloud RemoveStatisticalOutliers(const PointCloud& cloud, int k, double std_ratio);
// Voxel-grid average (the same fusion DenseMap uses) of any cloud.
PointCloud VoxelDownsample(const PointCloud& cloud, double voxel_size_m);

// ---- PLY ----
struct PlyWriteOptions {
  bool binary = true;           // binary_little_endian (default) or ascii
  bool write_normals = true;    // when the cloud has them
  // Called every ~64k points with the number written so far (progress; a throw
  // aborts the write and leaves no file behind).
  std::function<void(size_t)> on_progress;
};
// x y z (float) red green blue (uchar) [nx ny nz (float)]; readable by PCL,
// MeshLab, CloudCompare. Written atomically: temporary file + rename.
void WritePly(const std::string& path, const PointCloud& cloud,
              const PlyWriteOptions& options = {});
// Mesh PLY: vertex x y z red green blue, face vertex_indices (uchar count, int
// indices); binary or ascii per options (normals and progress ignored). Atomic.
void WritePly(const std::string& path, const TriangleMesh& mesh, const PlyWriteOptions& options = {});
// Reads a mesh PLY (vertices as ReadPly, faces with 3 or more indices, fanned
// into triangles). Throws s2d::Error naming the file on a bad index or truncation.
TriangleMesh ReadMeshPly(const std::string& path);
// Reads vertex x y z [red green blue] [nx ny nz] from ascii or binary_little_endian
// PLY (any scalar types; other properties and elements are skipped). Throws
// s2d::Error naming the file on bad headers or truncated data.
PointCloud ReadPly(const std::string& path);

// ---- Map accuracy ----
struct MapAccuracy {
  size_t map_points = 0;
  size_t gt_points = 0;
  double median_m = 0;      // median distance of map points to the GT surface
  double mean_m = 0;        // mean of the same
  double p90_m = 0;         // 90th percentile of the same
  double completeness = 0;  // fraction of GT points with a map point within threshold_m
  // Fraction of map points within threshold_m of the GT surface: completeness
  // cannot see points off the surface (a wrong depth ramp even adds to it
  // where it crosses one).
  double precision = 0;
  double threshold_m = 0.05;
};
// Distances through PCL kd-trees. Accuracy: map point to the GT surface, i.e. to
// the plane of its 8 nearest GT points where they are flat and the point lies
// over them, else to the nearest GT point (so the GT cloud must be dense, e.g.
// back-projected GT depth). Completeness: GT point to the nearest map point.
// Each statistic uses at most 200k evenly strided query points.
MapAccuracy EvaluateMap(const PointCloud& map, const PointCloud& gt, double threshold_m = 0.05);

// ---- Pictures ----
struct MapViewOptions {
  int width = 800;         // px per view
  int height = 600;        // px
  // World "up" direction; zero = estimate (least-variance axis of the cloud).
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> trajectory;  // camera centres, drawn as a line (optional)
  int point_radius_px = 1;  // splat half-size at the reference distance
};
// Two z-buffered point-splat renderings side by side (RGB, CV_8UC3): a top-down
// orthographic view and a perspective view from above one side.
cv::Mat RenderMapViews(const PointCloud& cloud, const MapViewOptions& options = {});
// The same, and below them (a second row) the mesh from the same two views,
// flat-shaded in its vertex colours, when it has triangles (tsdf fusion).
cv::Mat RenderMapViews(const PointCloud& cloud, const TriangleMesh& mesh,
                       const MapViewOptions& options = {});

}  // namespace s2d
