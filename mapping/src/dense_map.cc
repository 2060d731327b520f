#include "s2d/mapping/dense_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core/utility.hpp>
#include <unordered_map>
#include <utility>

#include "s2d/core/config.h"
#include "s2d/core/error.h"
#include "tsdf.h"
#include "voxel_grid.h"

namespace s2d {

void MappingConfig::Check() const {
  CheckField(fusion == "points" || fusion == "tsdf", "mapping", "fusion", fusion,
             "must be 'points' or 'tsdf'");
  if (fusion == "tsdf" || mesh) {
    CheckField(voxel_size_m > 0, "mapping", "voxel_size_m", voxel_size_m,
               fusion == "tsdf" ? "must be > 0 with fusion tsdf" : "must be > 0 with mesh: true");
    CheckField(truncation_m >= voxel_size_m && std::isfinite(truncation_m), "mapping",
               "truncation_m", truncation_m, "must be >= voxel_size_m");
    CheckField(min_keyframes >= 1 && min_keyframes <= 1000, "mapping", "min_keyframes",
               min_keyframes, "must be in [1, 1000]");
    CheckField(consistency_tolerance_m > 0 && consistency_tolerance_m <= truncation_m, "mapping",
               "consistency_tolerance_m", consistency_tolerance_m, "must be in (0, truncation_m]");
  }
  // 0 keeps every point; a tiny voxel would overflow the voxel keys and
  // collapse the map instead of refining it.
  CheckField(voxel_size_m == 0 || (voxel_size_m >= 1e-3 && voxel_size_m <= 10), "mapping",
             "voxel_size_m", voxel_size_m, "must be 0 (no fusion) or in [0.001, 10] m");
  CheckField(min_depth_m >= 0, "mapping", "min_depth_m", min_depth_m, "must be >= 0");
  CheckField(max_depth_m > min_depth_m, "mapping", "max_depth_m", max_depth_m,
             "must be > min_depth_m");
  CheckField(pixel_stride >= 1 && pixel_stride <= 64, "mapping", "pixel_stride", pixel_stride,
             "must be in [1, 64]");
  CheckField(max_depth_step >= 0 && std::isfinite(max_depth_step), "mapping", "max_depth_step",
             max_depth_step, "must be >= 0 (0 = keep depth-edge pixels)");
  CheckField(depth_ramp_reach_px >= 0 && depth_ramp_reach_px <= 64, "mapping",
             "depth_ramp_reach_px", depth_ramp_reach_px, "must be in [0, 64] (0 = off)");
  CheckField(max_depth_ramp > 0 && std::isfinite(max_depth_ramp), "mapping", "max_depth_ramp",
             max_depth_ramp, "must be > 0");
  CheckField(free_space_max_violations >= 0, "mapping", "free_space_max_violations",
             free_space_max_violations, "must be >= 0 (0 = off)");
  CheckField(free_space_tolerance > 0 && free_space_tolerance < 1, "mapping",
             "free_space_tolerance", free_space_tolerance, "must be in (0, 1)");
  CheckField(free_space_min_margin_m >= 0 && std::isfinite(free_space_min_margin_m), "mapping",
             "free_space_min_margin_m", free_space_min_margin_m, "must be >= 0");
  CheckField(occluded_max_violations >= 0, "mapping", "occluded_max_violations",
             occluded_max_violations, "must be >= 0 (0 = off)");
  CheckField(redundant_below_confidence >= 0 && redundant_below_confidence <= 1, "mapping",
             "redundant_below_confidence", redundant_below_confidence,
             "must be in [0, 1] (0 = off)");
  if (fusion == "points" && AnyVisibilityCheck()) {
    CheckField(keep_keyframe_clouds, "mapping", "keep_keyframe_clouds", "false",
               "the free-space, occlusion and redundancy checks need the keyframe clouds: set "
               "it true, or free_space_max_violations: 0, occluded_max_violations: 0 and "
               "redundant_below_confidence: 0 for a map without them");
  }
  CheckField(min_voxel_points >= 1, "mapping", "min_voxel_points", min_voxel_points,
             "must be >= 1");
  CheckField(outlier_neighbors >= 2, "mapping", "outlier_neighbors", outlier_neighbors,
             "must be >= 2");
  CheckField(outlier_std_ratio > 0, "mapping", "outlier_std_ratio", outlier_std_ratio,
             "must be > 0");
}

void PointCloud::Append(const PointCloud& other) {
  const bool keep_colors = (HasColors() || empty()) && other.HasColors();
  const bool keep_normals = (HasNormals() || empty()) && other.HasNormals();
  points.insert(points.end(), other.points.begin(), other.points.end());
  if (keep_colors) {
    colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  } else {
    colors.clear();
  }
  if (keep_normals) {
    normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  } else {
    normals.clear();
  }
}

namespace {

void CheckDepthScale(double scale) {
  Require(std::isfinite(scale) && scale > 0,
          "mapping: depth_scale must be > 0, got " + std::to_string(scale));
}

void CheckKeyframe(const KeyframeDepth& kf) {
  Require(kf.camera.IsValid(), "mapping: keyframe camera is not set");
  Require(kf.depth.type() == CV_32FC1, "mapping: keyframe depth must be CV_32F metres");
  Require(kf.depth.cols == kf.camera.width() && kf.depth.rows == kf.camera.height(),
          "mapping: keyframe depth is " + std::to_string(kf.depth.cols) + "x" +
              std::to_string(kf.depth.rows) + " but the camera is " + kf.camera.ToString());
  if (!kf.trusted.empty()) {
    Require(kf.trusted.type() == CV_8UC1 && kf.trusted.size() == kf.depth.size(),
            "mapping: trusted mask must be CV_8U of the depth's size");
  }
  if (!kf.rgb.empty()) {
    Require(kf.rgb.type() == CV_8UC3 && kf.rgb.size() == kf.depth.size(),
            "mapping: keyframe rgb must be CV_8UC3 of the depth's size");
  }
  if (!kf.tsdf_weight.empty()) {
    Require(kf.tsdf_weight.type() == CV_32FC1 && kf.tsdf_weight.size() == kf.depth.size(),
            "mapping: keyframe tsdf_weight must be CV_32F of the depth's size");
  }
  if (!kf.confidence.empty()) {
    Require(kf.confidence.type() == CV_32FC1 && kf.confidence.size() == kf.depth.size(),
            "mapping: keyframe confidence must be CV_32F of the depth's size");
  }
  CheckDepthScale(kf.depth_scale);
}

}  // namespace

namespace internal {

// Normalised ray (x/z, y/z) of every pixel; with distortion this is the
// expensive part of back-projection, so DenseMap caches one table per camera.
RayTable::RayTable(const PinholeCamera& camera) : camera_(camera) {
  if (!camera.HasDistortion()) return;
  table_.resize(static_cast<size_t>(camera.width()) * camera.height());
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const Eigen::Vector3d ray = camera.Unproject(Eigen::Vector2d(u, v), 1.0);
      table_[static_cast<size_t>(v) * camera.width() + u] =
          Eigen::Vector2f(static_cast<float>(ray.x()), static_cast<float>(ray.y()));
    }
  }
}

Eigen::Vector2f RayTable::Ray(int u, int v) const {
  if (!table_.empty()) return table_[static_cast<size_t>(v) * camera_.width() + u];
  return Eigen::Vector2f(static_cast<float>((u - camera_.cx()) / camera_.fx()),
                         static_cast<float>((v - camera_.cy()) / camera_.fy()));
}

// True when a 4-neighbour's depth differs from depth(u, v) by more than
// max_depth_step of it, or the pixel depth_ramp_reach_px away in x or y by
// more than max_depth_ramp of it; a pixel without depth (0) counts as an edge.
// Both tests off (0): never.
bool OnDepthEdge(const cv::Mat& depth, int u, int v, const MappingConfig& config) {
  const float z = depth.at<float>(v, u);
  const auto differs = [&](int reach, double fraction) {
    const float tolerance = static_cast<float>(fraction) * z;
    const int du[4] = {reach, -reach, 0, 0}, dv[4] = {0, 0, reach, -reach};
    for (int k = 0; k < 4; ++k) {
      const int x = u + du[k], y = v + dv[k];
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      if (!(std::abs(depth.at<float>(y, x) - z) <= tolerance)) return true;
    }
    return false;
  };
  return (config.max_depth_step > 0 && differs(1, config.max_depth_step)) ||
         (config.depth_ramp_reach_px > 0 &&
          differs(config.depth_ramp_reach_px, config.max_depth_ramp));
}

PointCloud BackProject(const KeyframeDepth& kf, const MappingConfig& config, const RayTable& rays,
                       const Eigen::Isometry3d& world_from_cam, std::vector<float>* confidence) {
  CheckKeyframe(kf);
  const Eigen::Matrix3f rotation = world_from_cam.rotation().cast<float>();
  const Eigen::Vector3f translation = world_from_cam.translation().cast<float>();
  const float min_depth = static_cast<float>(config.min_depth_m);
  const float max_depth = static_cast<float>(config.max_depth_m);
  const int stride = config.pixel_stride;
  PointCloud cloud;
  cloud.points.reserve(static_cast<size_t>(kf.depth.total() / (stride * stride)));
  cloud.colors.reserve(cloud.points.capacity());
  for (int v = 0; v < kf.depth.rows; v += stride) {
    const float* depth = kf.depth.ptr<float>(v);
    const uint8_t* trusted = kf.trusted.empty() ? nullptr : kf.trusted.ptr<uint8_t>(v);
    const cv::Vec3b* rgb = kf.rgb.empty() ? nullptr : kf.rgb.ptr<cv::Vec3b>(v);
    const float* conf = kf.confidence.empty() ? nullptr : kf.confidence.ptr<float>(v);
    for (int u = 0; u < kf.depth.cols; u += stride) {
      const float z = depth[u];
      // NaN fails both comparisons and is dropped too.
      if (!(z >= min_depth && z <= max_depth)) continue;
      if (trusted && trusted[u] == 0) continue;
      if (OnDepthEdge(kf.depth, u, v, config)) continue;
      const Eigen::Vector2f ray = rays.Ray(u, v);
      const Eigen::Vector3f point_in_cam(ray.x() * z, ray.y() * z, z);
      cloud.points.push_back(rotation * point_in_cam + translation);
      cloud.colors.push_back(rgb ? rgb[u] : cv::Vec3b(160, 160, 160));
      if (confidence) confidence->push_back(conf ? conf[u] : 1.f);
    }
  }
  return cloud;
}

// The depth of the pixels BackProject would map (trusted, in range, off depth
// edges; every pixel, not only every stride-th), 0 elsewhere.
cv::Mat MappableDepth(const KeyframeDepth& kf, const MappingConfig& config, size_t* strided_count) {
  const float min_depth = static_cast<float>(config.min_depth_m);
  const float max_depth = static_cast<float>(config.max_depth_m);
  cv::Mat out(kf.depth.size(), CV_32F, cv::Scalar(0));
  size_t count = 0;
  for (int v = 0; v < kf.depth.rows; ++v) {
    const float* depth = kf.depth.ptr<float>(v);
    const uint8_t* trusted = kf.trusted.empty() ? nullptr : kf.trusted.ptr<uint8_t>(v);
    float* o = out.ptr<float>(v);
    for (int u = 0; u < kf.depth.cols; ++u) {
      const float z = depth[u];
      if (!(z >= min_depth && z <= max_depth)) continue;
      if (trusted && trusted[u] == 0) continue;
      if (OnDepthEdge(kf.depth, u, v, config)) continue;
      o[u] = z;
      count += v % config.pixel_stride == 0 && u % config.pixel_stride == 0;
    }
  }
  if (strided_count) *strided_count = count;
  return out;
}

// ---- VoxelGrid ----
int64_t VoxelGrid::Key(const Eigen::Vector3f& p) const {
  // 21 bits per axis: +-1M voxels (20 km at 2 cm) is plenty for a room-scale map.
  constexpr int64_t kHalf = 1 << 20;
  constexpr int64_t kMask = (1 << 21) - 1;
  const auto index = [&](float x) {
    int64_t i = static_cast<int64_t>(std::floor(x * inv_size_)) + kHalf;
    return std::min<int64_t>(std::max<int64_t>(i, 0), kMask);
  };
  return (index(p.x()) << 42) | (index(p.y()) << 21) | index(p.z());
}

void VoxelGrid::Add(const Eigen::Vector3f& p, const cv::Vec3b& c, float weight, float value) {
  Voxel& voxel = Find(Key(p));
  voxel.value_sum += double(weight) * value;
  voxel.sum += weight * p.cast<double>();
  voxel.color_sum += weight * Eigen::Vector3d(c[0], c[1], c[2]);
  voxel.weight += weight;
}

VoxelGrid::Voxel& VoxelGrid::Find(int64_t key) {
  // Load factor <= 1/2 keeps linear probes short.
  if (2 * (voxels_.size() + 1) > slot_keys_.size()) Rehash(std::max<size_t>(1024, 2 * slot_keys_.size()));
  const size_t mask = slot_keys_.size() - 1;
  // Fibonacci hashing: neighbouring voxels differ in the low bits of each axis.
  size_t slot = static_cast<size_t>((static_cast<uint64_t>(key) * 0x9E3779B97F4A7C15ull) >> shift_);
  while (true) {
    const int64_t k = slot_keys_[slot];
    if (k == key) return voxels_[slot_voxels_[slot]];
    if (k == kEmpty) break;
    slot = (slot + 1) & mask;
  }
  slot_keys_[slot] = key;
  slot_voxels_[slot] = static_cast<uint32_t>(voxels_.size());
  keys_of_voxels_.push_back(key);
  return voxels_.emplace_back();
}

void VoxelGrid::Rehash(size_t num_slots) {
  size_t slots = 1;
  int bits = 0;
  while (slots < num_slots) {
    slots <<= 1;
    ++bits;
  }
  slot_keys_.assign(slots, kEmpty);
  slot_voxels_.assign(slots, 0);
  shift_ = 64 - bits;
  const size_t mask = slots - 1;
  for (size_t i = 0; i < keys_of_voxels_.size(); ++i) {
    size_t slot =
        static_cast<size_t>((static_cast<uint64_t>(keys_of_voxels_[i]) * 0x9E3779B97F4A7C15ull) >> shift_);
    while (slot_keys_[slot] != kEmpty) slot = (slot + 1) & mask;
    slot_keys_[slot] = keys_of_voxels_[i];
    slot_voxels_[slot] = static_cast<uint32_t>(i);
  }
}

void VoxelGrid::Reserve(size_t voxels) {
  voxels_.reserve(voxels);
  keys_of_voxels_.reserve(voxels);
  if (2 * voxels > slot_keys_.size()) Rehash(2 * voxels);
}

void VoxelGrid::Clear() {
  voxels_.clear();
  keys_of_voxels_.clear();
  std::fill(slot_keys_.begin(), slot_keys_.end(), kEmpty);
}

PointCloud VoxelGrid::Cloud(double min_weight) const {
  PointCloud cloud;
  cloud.points.reserve(voxels_.size());
  cloud.colors.reserve(voxels_.size());
  for (const Voxel& voxel : voxels_) {
    if (voxel.weight < min_weight) continue;
    cloud.points.push_back((voxel.sum / voxel.weight).cast<float>());
    const Eigen::Vector3d c = voxel.color_sum / voxel.weight;
    cloud.colors.emplace_back(static_cast<uint8_t>(std::lround(c.x())),
                              static_cast<uint8_t>(std::lround(c.y())),
                              static_cast<uint8_t>(std::lround(c.z())));
  }
  return cloud;
}

// Per-voxel weights of Cloud() in the same order (for keyframe clouds).
std::vector<float> VoxelGrid::Weights() const {
  std::vector<float> weights;
  weights.reserve(voxels_.size());
  for (const Voxel& voxel : voxels_) weights.push_back(static_cast<float>(voxel.weight));
  return weights;
}

std::vector<float> VoxelGrid::Values() const {
  std::vector<float> values;
  values.reserve(voxels_.size());
  for (const Voxel& voxel : voxels_)
    values.push_back(voxel.weight > 0 ? static_cast<float>(voxel.value_sum / voxel.weight) : 0.f);
  return values;
}

}  // namespace internal

PointCloud BackProjectTrusted(const KeyframeDepth& keyframe, const MappingConfig& config) {
  config.Check();
  CheckKeyframe(keyframe);
  return internal::BackProject(keyframe, config, internal::RayTable(keyframe.camera),
                               keyframe.world_from_cam);
}

PointCloud VoxelDownsample(const PointCloud& cloud, double voxel_size_m) {
  Require(voxel_size_m > 0, "VoxelDownsample: voxel_size_m must be > 0");
  internal::VoxelGrid grid(voxel_size_m);
  const cv::Vec3b grey(160, 160, 160);
  for (size_t i = 0; i < cloud.size(); ++i) {
    grid.Add(cloud.points[i], cloud.HasColors() ? cloud.colors[i] : grey, 1.f);
  }
  PointCloud out = grid.Cloud(0);
  if (!cloud.HasColors()) out.colors.clear();
  return out;
}

// ---- DenseMap ----
struct DenseMap::Impl {
  // A keyframe's contribution in its own camera frame, already voxelised there
  // (bounded size per keyframe), so it can be re-posed without the depth image.
  struct KeyframeCloud {
    PinholeCamera camera;
    Eigen::Isometry3d world_from_cam;
    double depth_scale = 1;  // applied to points_in_cam already
    std::vector<Eigen::Vector3f> points_in_cam;
    std::vector<cv::Vec3b> colors;
    std::vector<float> weights;
    std::vector<float> confidence;  // per point: the densifier's, averaged (1 without)
  };

  // tsdf: what integration needs to run again with another pose.
  struct KeyframeImage {
    PinholeCamera camera;
    Eigen::Isometry3d world_from_cam;
    cv::Mat depth;  // MappableDepth, depth_scale applied
    cv::Mat rgb, weight;  // weight: KeyframeDepth::tsdf_weight, else its confidence
    double depth_scale = 1;
  };

  explicit Impl(const MappingConfig& c)
      : config(c), grid(c.voxel_size_m > 0 ? c.voxel_size_m : 1.0) {
    if (c.fusion == "tsdf" || c.mesh) {
      internal::TsdfOptions o;
      o.voxel_size = static_cast<float>(c.voxel_size_m);
      o.truncation = static_cast<float>(c.truncation_m);
      o.tolerance = static_cast<float>(c.consistency_tolerance_m);
      o.min_keyframes = c.min_keyframes;
      tsdf = std::make_unique<internal::TsdfVolume>(o);
    }
  }

  void Integrate(const KeyframeImage& kf) {
    tsdf->Integrate(kf.camera, Rays(kf.camera), kf.world_from_cam, kf.depth, kf.rgb, kf.weight,
                    config.pixel_stride);
  }

  const internal::RayTable& Rays(const PinholeCamera& camera) {
    const std::string key = camera.ToString();
    auto it = ray_tables.find(key);
    if (it == ray_tables.end()) {
      if (ray_tables.size() > 8) ray_tables.clear();  // bounded cache
      it = ray_tables.emplace(key, std::make_unique<internal::RayTable>(camera)).first;
    }
    return *it->second;
  }

  // Adds kf's points (those `keep` marks, all when empty) to `into` / `into_raw`.
  void FuseInto(const KeyframeCloud& kf, const std::vector<char>& keep, internal::VoxelGrid* into,
                PointCloud* into_raw) const {
    const Eigen::Matrix3f rotation = kf.world_from_cam.rotation().cast<float>();
    const Eigen::Vector3f translation = kf.world_from_cam.translation().cast<float>();
    for (size_t i = 0; i < kf.points_in_cam.size(); ++i) {
      if (!keep.empty() && !keep[i]) continue;
      AddWorldPoint(rotation * kf.points_in_cam[i] + translation, kf.colors[i], kf.weights[i], into,
                    into_raw);
    }
  }
  void Fuse(const KeyframeCloud& kf) { FuseInto(kf, {}, &grid, &raw); }

  // Into the voxel grid, or every point into the raw cloud (voxel_size_m 0).
  void AddWorldPoint(const Eigen::Vector3f& p, const cv::Vec3b& c, float w,
                     internal::VoxelGrid* into, PointCloud* into_raw) const {
    if (config.voxel_size_m > 0) {
      into->Add(p, c, w);
    } else {
      into_raw->points.push_back(p);
      into_raw->colors.push_back(c);
    }
  }

  bool PointsFusion() const { return config.fusion != "tsdf"; }

  void Refuse() {
    if (tsdf) {
      tsdf->Clear();
      for (const auto& [id, kf] : images) Integrate(kf);
    }
    if (!PointsFusion()) return;
    grid.Clear();
    raw = PointCloud();
    for (const auto& [id, kf] : keyframes) Fuse(kf);
  }

  // What one keyframe sees: its nearest surface per 4x4-pixel cell, from its
  // own cloud. Cells follow the pinhole model without distortion, for the
  // buffer and the points tested against it alike.
  struct SeenDepth {
    static constexpr int kCell = 4;
    Eigen::Isometry3f cam_from_world;
    float fx, fy, cx, cy;
    int cols, rows;
    std::vector<float> nearest;  // metres; infinity = nothing seen

    int CellOf(const Eigen::Vector3f& q) const {  // q in this camera; -1 outside
      if (!(q.z() > 0)) return -1;
      const float x = fx * q.x() / q.z() + cx, y = fy * q.y() / q.z() + cy;
      if (!(x >= 0 && y >= 0 && x < cols && y < rows)) return -1;
      return static_cast<int>(y) * cols + static_cast<int>(x);
    }
  };

  static SeenDepth SeenBy(const KeyframeCloud& kf) {
    SeenDepth b;
    constexpr int kCell = SeenDepth::kCell;
    b.cam_from_world = kf.world_from_cam.inverse().cast<float>();
    b.fx = static_cast<float>(kf.camera.fx()) / kCell;
    b.fy = static_cast<float>(kf.camera.fy()) / kCell;
    b.cx = static_cast<float>(kf.camera.cx()) / kCell;
    b.cy = static_cast<float>(kf.camera.cy()) / kCell;
    b.cols = (kf.camera.width() + kCell - 1) / kCell;
    b.rows = (kf.camera.height() + kCell - 1) / kCell;
    const float inf = std::numeric_limits<float>::infinity();
    std::vector<float> nearest(static_cast<size_t>(b.cols) * b.rows, inf);
    for (const Eigen::Vector3f& q : kf.points_in_cam) {
      const int cell = b.CellOf(q);
      if (cell >= 0) nearest[cell] = std::min(nearest[cell], q.z());
    }
    // Edges sit a few pixels apart in two keyframes' depth (pose error,
    // densifier blur): a cell holds the nearest surface of its 3x3 neighbours.
    b.nearest.assign(nearest.size(), inf);
    for (int v = 0; v < b.rows; ++v) {
      for (int u = 0; u < b.cols; ++u) {
        float z = nearest[static_cast<size_t>(v) * b.cols + u];
        if (!std::isfinite(z)) continue;  // nothing seen here
        for (int vv = std::max(0, v - 1); vv <= std::min(b.rows - 1, v + 1); ++vv)
          for (int uu = std::max(0, u - 1); uu <= std::min(b.cols - 1, u + 1); ++uu)
            z = std::min(z, nearest[static_cast<size_t>(vv) * b.cols + uu]);
        b.nearest[static_cast<size_t>(v) * b.cols + u] = z;
      }
    }
    return b;
  }

  // Which points of each keyframe's cloud (in the order of `keyframes`) the
  // two visibility checks keep. Free space: a point that
  // free_space_max_violations keyframes see past (their surface along its ray
  // lies beyond it by more than free_space_tolerance of its depth and more
  // than free_space_min_margin_m) floats where they look through. Occlusion:
  // a point behind the surface that occluded_max_violations other keyframes
  // map in front of it along its own keyframe's ray (same tolerance and
  // margin) was predicted too far. Only points that pass the free-space check
  // count as such a surface, so a floating keyframe blocks nothing. Then the
  // redundancy check (DropRedundant) among the points both keep.
  std::vector<std::vector<char>> VisibilityChecked() const {
    std::vector<const KeyframeCloud*> kfs;
    std::vector<SeenDepth> seen;
    for (const auto& [id, kf] : keyframes) {
      kfs.push_back(&kf);
      seen.push_back(SeenBy(kf));
    }
    const float keep_ratio = 1.f - static_cast<float>(config.free_space_tolerance);
    const float min_margin = static_cast<float>(config.free_space_min_margin_m);
    const auto in_front_of = [&](float z, float surface) {
      return std::isfinite(surface) && z < keep_ratio * surface && z < surface - min_margin;
    };
    // Keyframes are judged independently: OpenCV's threads share them
    // (std::vector<char>, not <bool>, so that they write apart).
    const int n = static_cast<int>(kfs.size());
    std::vector<std::vector<char>> keep(kfs.size());
    const int max_seen_past = config.free_space_max_violations;
    cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& range) {
      for (int k = range.start; k < range.end; ++k) {
        keep[k].assign(kfs[k]->points_in_cam.size(), 1);
        if (max_seen_past <= 0) continue;
        const Eigen::Isometry3f world_from_k = kfs[k]->world_from_cam.cast<float>();
        for (size_t i = 0; i < keep[k].size(); ++i) {
          const Eigen::Vector3f w = world_from_k * kfs[k]->points_in_cam[i];
          int votes = 0;
          for (size_t b = 0; b < seen.size() && votes < max_seen_past; ++b) {
            const Eigen::Vector3f q = seen[b].cam_from_world * w;
            const int cell = seen[b].CellOf(q);
            votes += cell >= 0 && in_front_of(q.z(), seen[b].nearest[cell]);
          }
          keep[k][i] = votes < max_seen_past;
        }
      }
    });
    std::vector<std::vector<char>> kept = keep;
    if (config.occluded_max_violations > 0) DropOccluded(kfs, seen, in_front_of, keep, &kept);
    if (config.redundant_below_confidence > 0) DropRedundant(kfs, seen, in_front_of, &kept);
    return kept;
  }

  // The occlusion check: a point of keyframe j goes when
  // occluded_max_violations other keyframes map a point that the free-space
  // check keeps (`blockers`) in front of j's nearest surface in its cell.
  template <class InFrontOf>
  void DropOccluded(const std::vector<const KeyframeCloud*>& kfs,
                    const std::vector<SeenDepth>& seen, const InFrontOf& in_front_of,
                    const std::vector<std::vector<char>>& blockers,
                    std::vector<std::vector<char>>* kept) const {
    const int n = static_cast<int>(kfs.size());
    cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& range) {
      for (int j = range.start; j < range.end; ++j) {
        const SeenDepth& mine = seen[j];
        // Per cell: how many other keyframes map a point in front of this one's
        // nearest surface there (`last` counts each keyframe once).
        std::vector<int> in_front(mine.nearest.size(), 0), last(mine.nearest.size(), -1);
        for (int k = 0; k < n; ++k) {
          if (k == j) continue;
          const Eigen::Isometry3f j_from_k =
              mine.cam_from_world * kfs[k]->world_from_cam.cast<float>();
          for (size_t i = 0; i < kfs[k]->points_in_cam.size(); ++i) {
            if (!blockers[k][i]) continue;
            const Eigen::Vector3f q = j_from_k * kfs[k]->points_in_cam[i];
            const int cell = mine.CellOf(q);
            if (cell < 0 || last[cell] == k) continue;
            if (in_front_of(q.z(), mine.nearest[cell])) {
              last[cell] = k;
              ++in_front[cell];
            }
          }
        }
        std::vector<char>& keep = (*kept)[j];
        for (size_t i = 0; i < keep.size(); ++i) {
          const int cell = mine.CellOf(kfs[j]->points_in_cam[i]);
          if (cell >= 0 && in_front[cell] >= config.occluded_max_violations) keep[i] = 0;
        }
      }
    });
  }

  // The redundancy check: a point less confident than
  // redundant_below_confidence goes where another keyframe's kept point, at
  // least that confident and more confident than it, lies in the same cell of
  // that keyframe's view, unless that keyframe's surface there is in front of
  // the point (then it does not see the point's place).
  template <class InFrontOf>
  void DropRedundant(const std::vector<const KeyframeCloud*>& kfs,
                     const std::vector<SeenDepth>& seen, const InFrontOf& in_front_of,
                     std::vector<std::vector<char>>* kept) const {
    const int n = static_cast<int>(kfs.size());
    const float threshold = static_cast<float>(config.redundant_below_confidence);
    // Per keyframe and cell: its most confident kept point's confidence.
    std::vector<std::vector<float>> best(kfs.size());
    for (int b = 0; b < n; ++b) {
      best[b].assign(seen[b].nearest.size(), 0.f);
      for (size_t i = 0; i < kfs[b]->points_in_cam.size(); ++i) {
        const int cell = (*kept)[b][i] ? seen[b].CellOf(kfs[b]->points_in_cam[i]) : -1;
        if (cell >= 0) best[b][cell] = std::max(best[b][cell], kfs[b]->confidence[i]);
      }
    }
    cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& range) {
      for (int k = range.start; k < range.end; ++k) {
        const Eigen::Isometry3f world_from_k = kfs[k]->world_from_cam.cast<float>();
        std::vector<char>& keep = (*kept)[k];
        for (size_t i = 0; i < keep.size(); ++i) {
          const float confidence = kfs[k]->confidence[i];
          if (!keep[i] || confidence >= threshold) continue;
          const Eigen::Vector3f w = world_from_k * kfs[k]->points_in_cam[i];
          for (int b = 0; b < n; ++b) {
            if (b == k) continue;
            const Eigen::Vector3f q = seen[b].cam_from_world * w;
            const int cell = seen[b].CellOf(q);
            if (cell < 0 || best[b][cell] < threshold || best[b][cell] <= confidence) continue;
            if (in_front_of(seen[b].nearest[cell], q.z())) continue;
            keep[i] = 0;
            break;
          }
        }
      }
    });
  }

  MappingConfig config;
  internal::VoxelGrid grid;
  PointCloud raw;  // voxel_size_m <= 0: every point
  std::map<int64_t, KeyframeCloud> keyframes;
  std::unique_ptr<internal::TsdfVolume> tsdf;  // fusion "tsdf", or config.mesh
  std::map<int64_t, KeyframeImage> images;     // tsdf with keep_keyframe_clouds
  std::map<int64_t, bool> seen;
  std::unordered_map<std::string, std::unique_ptr<internal::RayTable>> ray_tables;
  size_t input_points = 0;
};

DenseMap::DenseMap(const MappingConfig& config) {
  config.Check();
  impl_ = std::make_unique<Impl>(config);
}
DenseMap::~DenseMap() = default;
DenseMap::DenseMap(DenseMap&&) noexcept = default;
DenseMap& DenseMap::operator=(DenseMap&&) noexcept = default;

size_t DenseMap::AddKeyframe(int64_t keyframe_id, const KeyframeDepth& given) {
  CheckKeyframe(given);
  KeyframeDepth keyframe = given;
  if (given.depth_scale != 1) keyframe.depth = given.depth * given.depth_scale;
  Impl& m = *impl_;
  const MappingConfig& config = m.config;
  m.seen[keyframe_id] = true;
  const bool replaced = m.images.count(keyframe_id) > 0 || m.keyframes.count(keyframe_id) > 0;
  if (m.tsdf) {
    size_t count = 0;
    Impl::KeyframeImage image{
        keyframe.camera,
        keyframe.world_from_cam,
        internal::MappableDepth(keyframe, config, &count),
        keyframe.rgb,
        keyframe.tsdf_weight.empty() ? keyframe.confidence : keyframe.tsdf_weight,
        keyframe.depth_scale};
    if (!config.keep_keyframe_clouds) {
      m.Integrate(image);
    } else {
      m.images[keyframe_id] = std::move(image);
      if (!replaced) m.Integrate(m.images[keyframe_id]);
    }
    if (!m.PointsFusion()) {
      m.input_points += count;
      if (replaced && config.keep_keyframe_clouds) m.Refuse();
      return count;
    }
  }
  if (!config.keep_keyframe_clouds) {
    const PointCloud cloud =
        internal::BackProject(keyframe, config, m.Rays(keyframe.camera), keyframe.world_from_cam);
    for (size_t i = 0; i < cloud.size(); ++i)
      m.AddWorldPoint(cloud.points[i], cloud.colors[i], 1.f, &m.grid, &m.raw);
    m.input_points += cloud.size();
    return cloud.size();
  }
  std::vector<float> confidence;
  const PointCloud in_cam = internal::BackProject(keyframe, config, m.Rays(keyframe.camera),
                                                  Eigen::Isometry3d::Identity(), &confidence);
  Impl::KeyframeCloud kf;
  kf.camera = keyframe.camera;
  kf.world_from_cam = keyframe.world_from_cam;
  kf.depth_scale = keyframe.depth_scale;
  if (config.voxel_size_m > 0) {
    // Half the map voxel: keeps detail for re-posing while bounding the size.
    internal::VoxelGrid local(config.voxel_size_m * 0.5);
    local.Reserve(in_cam.size());
    for (size_t i = 0; i < in_cam.size(); ++i)
      local.Add(in_cam.points[i], in_cam.colors[i], 1.f, confidence[i]);
    PointCloud down = local.Cloud(0);
    kf.points_in_cam = std::move(down.points);
    kf.colors = std::move(down.colors);
    kf.weights = local.Weights();
    kf.confidence = local.Values();
  } else {
    kf.points_in_cam = in_cam.points;
    kf.colors = in_cam.colors;
    kf.weights.assign(in_cam.size(), 1.f);
    kf.confidence = std::move(confidence);
  }
  m.input_points += in_cam.size();
  m.keyframes[keyframe_id] = std::move(kf);
  if (replaced) {
    m.Refuse();
  } else {
    m.Fuse(m.keyframes[keyframe_id]);
  }
  return in_cam.size();
}

void DenseMap::UpdatePoses(const std::map<int64_t, Eigen::Isometry3d>& world_from_cam,
                           const std::map<int64_t, double>& depth_scale) {
  Impl& m = *impl_;
  Require(m.config.keep_keyframe_clouds,
          "DenseMap::UpdatePoses needs mapping.keep_keyframe_clouds = true");
  for (const auto& [id, scale] : depth_scale) CheckDepthScale(scale);
  bool changed = false;
  // A new scale stretches the keyframe's points (or depth) about its camera.
  for (const auto& [id, scale] : depth_scale) {
    auto image = m.images.find(id);
    if (image != m.images.end() && scale != image->second.depth_scale) {
      image->second.depth = image->second.depth * (scale / image->second.depth_scale);
      image->second.depth_scale = scale;
      changed = true;
    }
    auto it = m.keyframes.find(id);
    if (it == m.keyframes.end() || scale == it->second.depth_scale) continue;
    const float factor = static_cast<float>(scale / it->second.depth_scale);
    for (Eigen::Vector3f& p : it->second.points_in_cam) p *= factor;
    it->second.depth_scale = scale;
    changed = true;
  }
  for (const auto& [id, pose] : world_from_cam) {
    auto image = m.images.find(id);
    if (image != m.images.end()) {
      image->second.world_from_cam = pose;
      changed = true;
    }
    auto it = m.keyframes.find(id);
    if (it == m.keyframes.end()) continue;
    it->second.world_from_cam = pose;
    changed = true;
  }
  if (changed) m.Refuse();
}

PointCloud DenseMap::Cloud() const {
  const Impl& m = *impl_;
  PointCloud cloud;
  if (!m.PointsFusion()) {
    TriangleMesh mesh = m.tsdf->ExtractMesh();
    cloud.points = std::move(mesh.vertices);
    cloud.colors = std::move(mesh.colors);
  } else {
    if (m.config.AnyVisibilityCheck()) {
      // The checks judge each keyframe's own points; the survivors are fused anew.
      const std::vector<std::vector<char>> keep = m.VisibilityChecked();
      internal::VoxelGrid kept(m.config.voxel_size_m > 0 ? m.config.voxel_size_m : 1.0);
      size_t j = 0;
      for (const auto& [id, kf] : m.keyframes) m.FuseInto(kf, keep[j++], &kept, &cloud);
      if (m.config.voxel_size_m > 0) cloud = kept.Cloud(m.config.min_voxel_points);
    } else {
      cloud = m.config.voxel_size_m > 0 ? m.grid.Cloud(m.config.min_voxel_points) : m.raw;
    }
  }
  if (m.config.remove_outliers && cloud.size() > static_cast<size_t>(m.config.outlier_neighbors)) {
    cloud = RemoveStatisticalOutliers(cloud, m.config.outlier_neighbors, m.config.outlier_std_ratio);
  }
  return cloud;
}

TriangleMesh DenseMap::Mesh() const {
  return impl_->tsdf ? impl_->tsdf->ExtractMesh() : TriangleMesh();
}

size_t DenseMap::NumVoxels() const {
  if (!impl_->PointsFusion()) return impl_->tsdf->NumObservedVoxels();
  return impl_->config.voxel_size_m > 0 ? impl_->grid.size() : impl_->raw.size();
}
size_t DenseMap::NumKeyframes() const { return impl_->seen.size(); }
size_t DenseMap::NumInputPoints() const { return impl_->input_points; }
const MappingConfig& DenseMap::config() const { return impl_->config; }

}  // namespace s2d
