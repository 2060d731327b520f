#pragma once
// The keyframe pipeline for a SLAM system that embeds s2d: landmarks (or sparse
// depth) -> densify -> trusted region -> fusion, on one worker thread fed through
// a bounded queue, so that the host's tracking thread only hands keyframes over.
//
//   s2d::DenseMapper mapper(camera, options);        // builds the densifier (throws on a bad model)
//   mapper.AddKeyframe({id, rgb, world_from_cam, landmarks_in_world});   // any thread
//   mapper.UpdatePoses(refined, scales);             // after BA / loop closure: re-fuse
//   mapper.Flush();                                  // wait for the queue to drain
//   mapper.Save("out");                              // map.ply, mesh.ply, map_views.png as one unit
//
// The public types are s2d's own (core, densify options), Eigen and OpenCV only.
//
// Why the densify header is part of this one: DenseMapper exists to run s2d's
// densifiers, so how to build one (DepthPredictorOptions: backend, model file,
// trusted region, confidence) is its configuration, and what a host densifier
// returns is DensePrediction. Both are plain structs of standard and OpenCV
// types (densify/depth_predictor.h includes nothing else; LibTorch stays in
// densify/src). A mapping-owned copy of those fields would be a second list to
// keep in step with every new densify option. So mapping depends on densify
// (PUBLIC), and neither depends on vo: the layering is core <- densify <-
// mapping, with vo beside them on core only.
#include <cstddef>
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
#include "s2d/densify/depth_predictor.h"  // DepthPredictorOptions, DensePrediction: see above
#include "s2d/mapping/dense_map.h"

namespace s2d {

// What AddKeyframe does when queue_capacity keyframes already wait.
enum class QueueFullPolicy {
  kBlock,       // the caller waits until the worker takes one (no keyframe is lost)
  kDropOldest,  // the oldest waiting keyframe is discarded, the new one queued
  kReject,      // the new keyframe is not queued; AddKeyframe returns false
};
// "block" / "drop_oldest" / "reject"; throws s2d::Error naming `field` otherwise.
QueueFullPolicy ParseQueueFullPolicy(const std::string& name,
                                     const std::string& field = "dense_mapper.when_full");
const char* Name(QueueFullPolicy policy);

// One LibTorch intra-op thread: the host's tracking needs the other core (on 2
// cores, 2 densify threads gave 5 input frames/s end to end in `s2d densemap`,
// 1 thread 23).
inline DepthPredictorOptions DenseMapperPredictorDefaults() {
  DepthPredictorOptions options;
  options.num_threads = 1;
  return options;
}

struct DenseMapperOptions {
  DepthPredictorOptions densify = DenseMapperPredictorDefaults();  // backend, model, trusted region
  MappingConfig mapping;
  int queue_capacity = 4;            // keyframes waiting for the worker, >= 1
  std::string when_full = "block";   // QueueFullPolicy: "block", "drop_oldest", "reject"
  int min_sparse_samples = 20;       // keyframes with fewer samples are skipped, >= 3
  // Hand the densifier's confidence to the map: each pixel's TSDF weight and
  // what mapping.redundant_below_confidence compares; else 1 everywhere.
  bool weight_by_confidence = true;

  template <class V>
  void VisitFields(V& v) {
    v("densify", densify);
    v("mapping", mapping);
    v("queue_capacity", queue_capacity);
    v("when_full", when_full);
    v("min_sparse_samples", min_sparse_samples);
    v("weight_by_confidence", weight_by_confidence);
  }
  // Throws s2d::Error naming the bad field (the densify options are checked
  // only when no custom densifier is given, see DenseMapper).
  void Check() const;
  QueueFullPolicy full_policy() const { return ParseQueueFullPolicy(when_full); }
};

// One keyframe from the host.
struct MapperKeyframe {
  int64_t id = 0;  // unique per keyframe: UpdatePoses refers to it
  cv::Mat rgb;     // CV_8UC3, RGB order (shared, not copied: do not write into it afterwards)
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  // Sparse samples: the landmarks it observes, in world coordinates (projected
  // with world_from_cam) ...
  std::vector<Eigen::Vector3d> landmarks_in_world;
  // ... or, when landmarks_in_world is empty, a CV_32F sparse depth image in the
  // units of the poses (0 = no sample) at the camera's resolution.
  cv::Mat sparse_depth;
};

// What the worker made of a keyframe (handed to the keyframe callback).
struct DensifiedKeyframe {
  int64_t id = 0;
  cv::Mat sparse;      // CV_32F, the samples that were densified
  cv::Mat depth;       // CV_32F dense depth
  cv::Mat trusted;     // CV_8U, non-zero = mapped
  cv::Mat confidence;  // CV_32F in [0, 1]
};

struct DenseMapperStats {
  size_t submitted = 0;             // AddKeyframe calls
  size_t queued = 0;                // waiting now
  size_t max_queued = 0;            // most ever waiting
  size_t rejected = 0;              // not queued (kReject)
  size_t dropped = 0;               // discarded from the queue (kDropOldest)
  size_t skipped_few_samples = 0;   // fewer than min_sparse_samples samples
  size_t densified = 0;             // densified and fused
  size_t far_samples_dropped = 0;   // samples beyond mapping.max_depth_m, not densified
  size_t pose_updates = 0;          // UpdatePoses calls that changed the map
  size_t map_keyframes = 0;         // keyframes in the map
  double blocked_ms = 0;            // callers' time waiting in AddKeyframe (kBlock)
  // The worker's time per stage, totals: wall, and CPU of the worker thread
  // (LibTorch's extra intra-op threads not included).
  double sparse_ms = 0, sparse_cpu_ms = 0;    // landmarks -> sparse depth, far samples out
  double densify_ms = 0, densify_cpu_ms = 0;  // the densifier
  double fuse_ms = 0, fuse_cpu_ms = 0;        // fusing into the map
};

// Sets sparse depths beyond max_depth_m to 0 (no sample) and returns how many:
// such a sample is a mis-triangulated landmark or one that could never be
// mapped, and a fill would spread it around. The mapper does this itself; it is
// public for hosts that prepare sparse depth of their own the same way.
size_t DropFarSamples(cv::Mat& sparse, double max_depth_m);

// One consistent view of the map (taken under one lock): what Save writes.
struct MapSnapshot {
  PointCloud cloud;
  TriangleMesh mesh;  // fusion tsdf or mapping.mesh; empty otherwise
  // Each fused keyframe's pose as the map uses it (after UpdatePoses), by id.
  std::map<int64_t, Eigen::Isometry3d> world_from_cam;
};

struct MapSaveOptions {
  PlyWriteOptions ply;         // map.ply and mesh.ply
  bool views = true;           // map_views.png
  MapViewOptions view;         // its trajectory and up: from the keyframe poses when left empty
};

// The paths written ("" for a file not written).
struct MapFiles {
  std::string map_ply, mesh_ply, views_png;
};

// Writes map.ply, mesh.ply (when the snapshot has a mesh) and map_views.png
// (points, and the mesh below them) into `dir`, each atomically but not as one
// unit: for a caller that stages a larger unit of its own (RunOutputs,
// core/file_util.h), as `s2d densemap` does with its trajectory and report.
// Throws s2d::Error, writing nothing, when the cloud is empty.
MapFiles WriteMapFiles(const std::string& dir, const MapSnapshot& snapshot,
                       const MapSaveOptions& options = {});

class DenseMapper {
 public:
  // A densifier of the host's own (instead of options.densify's backend); runs
  // on the worker thread. It returns depth (CV_32F) and trusted (CV_8U) at the
  // input's resolution; confidence may be empty (= 1).
  using Densifier = std::function<DensePrediction(const MapperKeyframe&, const cv::Mat& sparse)>;
  // Called on the worker thread after each keyframe was fused (previews,
  // evaluation); it must not call back into the mapper.
  using KeyframeCallback = std::function<void(const MapperKeyframe&, const DensifiedKeyframe&)>;

  // Checks the options, starts the worker and builds the predictor on it
  // (LibTorch's thread setting is per thread); a missing model throws here.
  DenseMapper(const PinholeCamera& camera, const DenseMapperOptions& options = {},
              Densifier densifier = {}, KeyframeCallback on_keyframe = {});
  // Drains the queue (every queued keyframe is still fused) and joins the worker.
  ~DenseMapper();
  DenseMapper(const DenseMapper&) = delete;
  DenseMapper& operator=(const DenseMapper&) = delete;

  // Thread-safe. Queues the keyframe; when the queue is full, follows
  // options.when_full. Returns false only when rejected. Rethrows an error of
  // the worker (the mapper then stops taking keyframes).
  bool AddKeyframe(MapperKeyframe keyframe);
  // Thread-safe. New poses for keyframes by id, in the map or still queued
  // (unknown ids are ignored; with mapping.keep_keyframe_clouds off only queued
  // ones can change), and optionally new depth scales: how much the map's
  // scale at a keyframe changed since it was added (a loop closure rescales
  // a monocular map; s2d::Keyframe::depth_scale), relative to the keyframe as
  // added. A queued keyframe is still densified from its samples as given
  // and fused with the newest pose and scale. The map is re-fused at once.
  void UpdatePoses(const std::map<int64_t, Eigen::Isometry3d>& world_from_cam,
                   const std::map<int64_t, double>& depth_scale = {});
  // Blocks until every queued keyframe is fused; rethrows an error of the worker.
  void Flush();

  // Thread-safe snapshots of the map as it is now (keyframes still queued are not in it).
  PointCloud Map() const;
  TriangleMesh Mesh() const;     // fusion tsdf or mapping.mesh; empty otherwise
  MapSnapshot Snapshot() const;  // cloud, mesh and poses of one moment
  // map.ply, mesh.ply (when there is a mesh) and map_views.png into `dir` as one unit
  // (RunOutputs: files of an earlier Save or run that this one does not write
  // are removed, a manifest.txt is written last, a kill never leaves a mix).
  // Call Flush() first to include every queued keyframe. Throws s2d::Error,
  // leaving `dir` as it was, for an empty map.
  MapFiles Save(const std::string& dir, const MapSaveOptions& options = {}) const;
  // Map() as PLY, written atomically (temporary file + rename).
  void WritePly(const std::string& path, const PlyWriteOptions& options = {}) const;
  // Mesh() as PLY, atomically; throws s2d::Error when the map makes no mesh
  // (points fusion without mapping.mesh).
  void WriteMeshPly(const std::string& path, const PlyWriteOptions& options = {}) const;
  DenseMapperStats Stats() const;
  const DenseMapperOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace s2d
