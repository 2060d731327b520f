#include "tsdf.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <unordered_set>

// The marching-cubes case tables (edgeTable, triTable) and the cube's corner and
// edge numbering come from PCL's header; only those constants are used, so
// nothing of pcl_surface is linked.
#include <pcl/surface/marching_cubes.h>

#include "voxel_grid.h"

namespace s2d::internal {
namespace {

constexpr int kB = TsdfVolume::kBlock;

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Corner offsets in PCL's numbering (marching_cubes.h): 0 (0,0,0), 1 (1,0,0),
// 2 (1,0,1), 3 (0,0,1), 4 (0,1,0), 5 (1,1,0), 6 (1,1,1), 7 (0,1,1).
const Eigen::Vector3i kCorner[8] = {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1},
                                    {0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1}};
// The two corners of each of the 12 edges, in the same numbering.
const int kEdge[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                          {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

}  // namespace

int64_t TsdfVolume::PackBlock(const Eigen::Vector3i& b) {
  constexpr int64_t kHalf = 1 << 20;
  constexpr int64_t kMask = (1 << 21) - 1;
  const auto f = [](int v) { return (static_cast<int64_t>(v) + kHalf) & kMask; };
  return (f(b.x()) << 42) | (f(b.y()) << 21) | f(b.z());
}

const TsdfVolume::Voxel* TsdfVolume::FindVoxel(const Eigen::Vector3i& voxel) const {
  const Eigen::Vector3i block(FloorDiv(voxel.x(), kB), FloorDiv(voxel.y(), kB),
                              FloorDiv(voxel.z(), kB));
  auto it = blocks_.find(PackBlock(block));
  if (it == blocks_.end()) return nullptr;
  const Eigen::Vector3i local = voxel - kB * block;
  return &it->second->voxels[(local.x() * kB + local.y()) * kB + local.z()];
}

void TsdfVolume::Clear() {
  blocks_.clear();
  integrations_ = 0;
}

size_t TsdfVolume::NumObservedVoxels() const {
  size_t n = 0;
  for (const auto& [key, block] : blocks_)
    for (const Voxel& v : block->voxels) n += v.weight > 0;
  return n;
}

bool TsdfVolume::Sample(const Eigen::Vector3f& point, float* sdf_m, int* keyframes) const {
  const Eigen::Vector3f g = point / options_.voxel_size;
  const Voxel* v = FindVoxel(Eigen::Vector3i(static_cast<int>(std::floor(g.x())),
                                             static_cast<int>(std::floor(g.y())),
                                             static_cast<int>(std::floor(g.z()))));
  if (!v || v->weight <= 0) return false;
  *sdf_m = v->tsdf * options_.truncation;
  if (keyframes) *keyframes = v->keyframes;
  return true;
}

void TsdfVolume::Integrate(const PinholeCamera& camera, const RayTable& rays,
                           const Eigen::Isometry3d& world_from_cam, const cv::Mat& depth,
                           const cv::Mat& rgb, const cv::Mat& weight, int stride) {
  ++integrations_;
  const float voxel = options_.voxel_size;
  const float trunc = options_.truncation;
  const float block_size = voxel * kB;
  const Eigen::Matrix3f rotation = world_from_cam.rotation().cast<float>();
  const Eigen::Vector3f translation = world_from_cam.translation().cast<float>();

  // 1. The blocks that the truncation band of any measured pixel passes through.
  std::unordered_set<int64_t> touched;
  std::vector<Eigen::Vector3i> new_blocks;
  const int steps = std::max(1, static_cast<int>(std::ceil(2 * trunc / (0.5f * block_size))));
  for (int v = 0; v < depth.rows; v += stride) {
    const float* z_row = depth.ptr<float>(v);
    for (int u = 0; u < depth.cols; u += stride) {
      const float z = z_row[u];
      if (!(z > 0)) continue;
      const Eigen::Vector2f ray = rays.Ray(u, v);
      const Eigen::Vector3f dir = rotation * Eigen::Vector3f(ray.x(), ray.y(), 1.f);
      for (int s = 0; s <= steps; ++s) {
        const float t = z - trunc + (2 * trunc) * s / steps;
        if (t <= 0) continue;
        const Eigen::Vector3f p = translation + t * dir;
        const Eigen::Vector3i b(static_cast<int>(std::floor(p.x() / block_size)),
                                static_cast<int>(std::floor(p.y() / block_size)),
                                static_cast<int>(std::floor(p.z() / block_size)));
        if (touched.insert(PackBlock(b)).second) new_blocks.push_back(b);
      }
    }
  }

  // 2. Projective update of every voxel of those blocks.
  const Eigen::Isometry3f cam_from_world = world_from_cam.inverse().cast<float>();
  const Eigen::Matrix3f cr = cam_from_world.rotation();
  const Eigen::Vector3f ct = cam_from_world.translation();
  const bool distorted = camera.HasDistortion();
  const float fx = static_cast<float>(camera.fx()), fy = static_cast<float>(camera.fy());
  const float cx = static_cast<float>(camera.cx()), cy = static_cast<float>(camera.cy());
  const float tolerance = options_.tolerance;
  // Blocks are created first; their voxels are then updated apart, on
  // OpenCV's threads (each voxel depends on this keyframe and itself only).
  std::vector<Block*> block_of(new_blocks.size());
  for (size_t n = 0; n < new_blocks.size(); ++n) {
    std::unique_ptr<Block>& block = blocks_[PackBlock(new_blocks[n])];
    if (!block) block = std::make_unique<Block>();
    block_of[n] = block.get();
  }
  cv::parallel_for_(cv::Range(0, static_cast<int>(new_blocks.size())), [&](const cv::Range& range) {
    for (int bi = range.start; bi < range.end; ++bi) {
      const Eigen::Vector3i& b = new_blocks[bi];
      Block* block = block_of[bi];
      const Eigen::Vector3f origin = b.cast<float>() * block_size;
      for (int i = 0; i < kB; ++i) {
        for (int j = 0; j < kB; ++j) {
          for (int k = 0; k < kB; ++k) {
            const Eigen::Vector3f centre =
                origin + voxel * Eigen::Vector3f(i + 0.5f, j + 0.5f, k + 0.5f);
            const Eigen::Vector3f pc = cr * centre + ct;
            if (pc.z() <= 1e-3f) continue;
            float uf, vf;
            if (distorted) {
              Eigen::Vector2d pixel;
              if (!camera.Project(pc.cast<double>(), &pixel)) continue;
              uf = static_cast<float>(pixel.x());
              vf = static_cast<float>(pixel.y());
            } else {
              uf = fx * pc.x() / pc.z() + cx;
              vf = fy * pc.y() / pc.z() + cy;
            }
            int u = static_cast<int>(std::lround(uf)), v = static_cast<int>(std::lround(vf));
            if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
            float d = depth.at<float>(v, u);
            if (!(d > 0)) {
              // A hole (sensor depth with a projected-pattern gap, a dropped edge
              // pixel): the nearest measured 8-neighbour stands in for it.
              for (int n = 0; n < 8 && !(d > 0); ++n) {
                static const int kDu[8] = {1, -1, 0, 0, 1, 1, -1, -1},
                                 kDv[8] = {0, 0, 1, -1, 1, -1, 1, -1};
                const int un = u + kDu[n], vn = v + kDv[n];
                if (un < 0 || vn < 0 || un >= depth.cols || vn >= depth.rows) continue;
                const float dn = depth.at<float>(vn, un);
                if (dn > 0) {
                  d = dn;
                  u = un;
                  v = vn;
                }
              }
              if (!(d > 0)) continue;
            }
            const float sdf = d - pc.z();
            if (sdf < -trunc) continue;  // behind the surface: unknown
            const float w = weight.empty() ? 1.f : weight.at<float>(v, u);
            if (!(w > 0)) continue;
            Voxel& voxel_ref = block->voxels[(i * kB + j) * kB + k];
            const float t = std::min(1.f, sdf / trunc);
            voxel_ref.tsdf = (voxel_ref.tsdf * voxel_ref.weight + t * w) / (voxel_ref.weight + w);
            voxel_ref.weight += w;
            if (std::abs(sdf) <= tolerance && voxel_ref.last_integration != integrations_) {
              voxel_ref.last_integration = integrations_;
              if (voxel_ref.keyframes < 0xffff) ++voxel_ref.keyframes;
            }
            if (sdf < trunc) {
              const cv::Vec3b c = rgb.empty() ? cv::Vec3b(160, 160, 160) : rgb.at<cv::Vec3b>(v, u);
              const float cw = voxel_ref.color_weight;
              voxel_ref.r = (voxel_ref.r * cw + c[0] * w) / (cw + w);
              voxel_ref.g = (voxel_ref.g * cw + c[1] * w) / (cw + w);
              voxel_ref.b = (voxel_ref.b * cw + c[2] * w) / (cw + w);
              voxel_ref.color_weight = cw + w;
            }
          }
        }
      }
    }
  });
}

TriangleMesh TsdfVolume::ExtractMesh() const {
  TriangleMesh mesh;
  const float voxel = options_.voxel_size;
  const int min_keyframes = options_.min_keyframes;
  // Vertex of an edge: keyed by the edge's lower voxel (20 bits per axis) and axis.
  std::unordered_map<int64_t, int> vertex_of_edge;
  const auto edge_key = [](const Eigen::Vector3i& lower, int axis) {
    constexpr int64_t kHalf = 1 << 19;
    constexpr int64_t kMask = (1 << 20) - 1;
    const auto f = [](int v) { return (static_cast<int64_t>(v) + kHalf) & kMask; };
    return (f(lower.x()) << 42) | (f(lower.y()) << 22) | (f(lower.z()) << 2) | axis;
  };
  // Iterating in a sorted block order makes the output independent of hashing.
  std::vector<int64_t> keys;
  keys.reserve(blocks_.size());
  for (const auto& [key, block] : blocks_) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  for (const int64_t key : keys) {
    const Block& block = *blocks_.at(key);
    constexpr int64_t kHalf = 1 << 20;
    constexpr int64_t kMask = (1 << 21) - 1;
    const Eigen::Vector3i b(static_cast<int>(((key >> 42) & kMask) - kHalf),
                            static_cast<int>(((key >> 21) & kMask) - kHalf),
                            static_cast<int>((key & kMask) - kHalf));
    for (int i = 0; i < kB; ++i) {
      for (int j = 0; j < kB; ++j) {
        for (int k = 0; k < kB; ++k) {
          const Eigen::Vector3i base = kB * b + Eigen::Vector3i(i, j, k);
          const Voxel* corner[8];
          bool ok = true;
          const bool inside = i < kB - 1 && j < kB - 1 && k < kB - 1;
          for (int c = 0; c < 8 && ok; ++c) {
            const Eigen::Vector3i& o = kCorner[c];
            corner[c] = inside ? &block.voxels[((i + o.x()) * kB + j + o.y()) * kB + k + o.z()]
                               : FindVoxel(base + o);
            ok = corner[c] && corner[c]->weight > 0 && corner[c]->keyframes >= min_keyframes;
          }
          if (!ok) continue;
          int cube = 0;
          for (int c = 0; c < 8; ++c)
            if (corner[c]->tsdf < 0) cube |= 1 << c;
          const unsigned edges = pcl::edgeTable[cube];
          if (edges == 0) continue;
          int vertex[12];
          for (int e = 0; e < 12; ++e) {
            if (!(edges & (1u << e))) continue;
            const int a = kEdge[e][0], c = kEdge[e][1];
            const Eigen::Vector3i lower = base + kCorner[a].cwiseMin(kCorner[c]);
            int axis = 0;
            while (kCorner[a][axis] == kCorner[c][axis]) ++axis;
            const int64_t ek = edge_key(lower, axis);
            auto found = vertex_of_edge.find(ek);
            if (found != vertex_of_edge.end()) {
              vertex[e] = found->second;
              continue;
            }
            const float ta = corner[a]->tsdf, tc = corner[c]->tsdf;
            const float mu = std::abs(tc - ta) > 1e-9f ? ta / (ta - tc) : 0.5f;
            const Eigen::Vector3f pa = (base + kCorner[a]).cast<float>() + Eigen::Vector3f::Constant(0.5f);
            const Eigen::Vector3f pc = (base + kCorner[c]).cast<float>() + Eigen::Vector3f::Constant(0.5f);
            mesh.vertices.push_back(voxel * (pa + mu * (pc - pa)));
            const auto mix = [&](float x, float y) {
              return static_cast<uint8_t>(std::lround(std::clamp(x + mu * (y - x), 0.f, 255.f)));
            };
            mesh.colors.emplace_back(mix(corner[a]->r, corner[c]->r), mix(corner[a]->g, corner[c]->g),
                                     mix(corner[a]->b, corner[c]->b));
            vertex[e] = static_cast<int>(mesh.vertices.size()) - 1;
            vertex_of_edge.emplace(ek, vertex[e]);
          }
          // Outward (towards free space, positive tsdf) along the field's gradient.
          Eigen::Vector3f gradient = Eigen::Vector3f::Zero();
          for (int c = 0; c < 8; ++c)
            gradient += corner[c]->tsdf * (kCorner[c].cast<float>() - Eigen::Vector3f::Constant(0.5f));
          for (int t = 0; pcl::triTable[cube][t] != -1; t += 3) {
            int v0 = vertex[pcl::triTable[cube][t]], v1 = vertex[pcl::triTable[cube][t + 1]],
                v2 = vertex[pcl::triTable[cube][t + 2]];
            if (v0 == v1 || v1 == v2 || v0 == v2) continue;
            const Eigen::Vector3f n = (mesh.vertices[v1] - mesh.vertices[v0])
                                          .cross(mesh.vertices[v2] - mesh.vertices[v0]);
            if (n.squaredNorm() == 0) continue;
            if (n.dot(gradient) < 0) std::swap(v1, v2);
            mesh.triangles.emplace_back(v0, v1, v2);
          }
        }
      }
    }
  }
  return mesh;
}

}  // namespace s2d::internal
