#include "s2d/mapping/dense_mapper.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <future>
#include <mutex>
#include <thread>

#include "s2d/core/config.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/timing.h"
#include "s2d/densify/sparse_depth.h"

namespace s2d {

QueueFullPolicy ParseQueueFullPolicy(const std::string& name, const std::string& field) {
  if (name == "block") return QueueFullPolicy::kBlock;
  if (name == "drop_oldest") return QueueFullPolicy::kDropOldest;
  if (name == "reject") return QueueFullPolicy::kReject;
  throw Error(field + " = '" + name + "': must be 'block', 'drop_oldest' or 'reject'");
}

const char* Name(QueueFullPolicy policy) {
  switch (policy) {
    case QueueFullPolicy::kBlock: return "block";
    case QueueFullPolicy::kDropOldest: return "drop_oldest";
    case QueueFullPolicy::kReject: return "reject";
  }
  return "?";
}

void DenseMapperOptions::Check() const {
  CheckField(queue_capacity >= 1, "dense_mapper", "queue_capacity", queue_capacity, "must be >= 1");
  CheckField(when_full == "block" || when_full == "drop_oldest" || when_full == "reject",
             "dense_mapper", "when_full", when_full, "must be 'block', 'drop_oldest' or 'reject'");
  CheckField(min_sparse_samples >= 3, "dense_mapper", "min_sparse_samples", min_sparse_samples,
             "must be >= 3 (a trusted region needs a triangle)");
  mapping.Check();
}

size_t DropFarSamples(cv::Mat& sparse, double max_depth_m) {
  Require(sparse.empty() || sparse.type() == CV_32FC1, "DropFarSamples: sparse depth must be CV_32F");
  const float max_depth = static_cast<float>(max_depth_m);
  size_t far = 0;
  for (int r = 0; r < sparse.rows; ++r) {
    float* z = sparse.ptr<float>(r);
    for (int c = 0; c < sparse.cols; ++c) {
      if (z[c] > max_depth) {
        z[c] = 0;
        ++far;
      }
    }
  }
  return far;
}

MapFiles WriteMapFiles(const std::string& dir, const MapSnapshot& snapshot,
                       const MapSaveOptions& options) {
  // An empty map.ply would look like a finished run.
  Require(!snapshot.cloud.empty(), dir + ": the map is empty (" +
                                       std::to_string(snapshot.world_from_cam.size()) +
                                       " keyframes fused): nothing written");
  MapFiles files;
  files.map_ply = JoinPath(dir, "map.ply");
  WritePly(files.map_ply, snapshot.cloud, options.ply);
  if (!snapshot.mesh.empty()) {
    files.mesh_ply = JoinPath(dir, "mesh.ply");
    WritePly(files.mesh_ply, snapshot.mesh, options.ply);
  }
  if (options.views) {
    MapViewOptions view = options.view;
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    for (const auto& [id, pose] : snapshot.world_from_cam) {
      up += pose.rotation() * Eigen::Vector3d(0, -1, 0);  // camera y points down
      if (options.view.trajectory.empty()) view.trajectory.push_back(pose.translation());
    }
    if (view.up.norm() == 0) view.up = up;
    files.views_png = JoinPath(dir, "map_views.png");
    WriteImage(files.views_png, RenderMapViews(snapshot.cloud, snapshot.mesh, view));
  }
  return files;
}

using Clock = SteadyClock;

struct DenseMapper::Impl {
  Impl(const PinholeCamera& camera, const DenseMapperOptions& options, Densifier densifier,
       KeyframeCallback on_keyframe)
      : camera(camera),
        options(options),
        policy(options.full_policy()),
        custom_densifier(std::move(densifier)),
        on_keyframe(std::move(on_keyframe)),
        map(options.mapping) {}

  const PinholeCamera camera;
  const DenseMapperOptions options;
  const QueueFullPolicy policy;
  const Densifier custom_densifier;
  const KeyframeCallback on_keyframe;

  // Queue state, statistics and the worker's error: guarded by `mutex`.
  mutable std::mutex mutex;
  std::condition_variable not_full, not_empty, idle;
  std::deque<MapperKeyframe> queue;
  bool busy = false;     // the worker holds a keyframe taken from the queue
  bool closing = false;  // destructor: drain, then stop
  std::exception_ptr error;
  DenseMapperStats stats;

  // The map and the newest pose of every keyframe given to UpdatePoses: guarded
  // by `map_mutex` (taken after `mutex` where both are held).
  mutable std::mutex map_mutex;
  DenseMap map;
  std::map<int64_t, Eigen::Isometry3d> latest_pose;
  std::map<int64_t, double> latest_scale;
  std::map<int64_t, Eigen::Isometry3d> fused_pose;  // of the keyframes in the map

  std::unique_ptr<DepthPredictor> predictor;  // worker thread only
  std::promise<void> ready;                   // the worker built its densifier (or failed)
  std::thread worker;

  void RethrowError() const {
    if (error) std::rethrow_exception(error);
  }

  void Run() {
    try {
      if (!custom_densifier) predictor = DepthPredictor::Create(options.densify);
    } catch (...) {
      ready.set_exception(std::current_exception());
      return;
    }
    ready.set_value();
    for (;;) {
      MapperKeyframe kf;
      {
        std::unique_lock<std::mutex> lock(mutex);
        not_empty.wait(lock, [&] { return !queue.empty() || closing; });
        if (queue.empty()) return;
        kf = std::move(queue.front());
        queue.pop_front();
        stats.queued = queue.size();
        busy = true;
        not_full.notify_one();
      }
      std::exception_ptr failure;
      try {
        Process(kf);
      } catch (...) {
        failure = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex);
      busy = false;
      if (failure) {
        // Sticky: the host sees it on its next call; what is queued is dropped.
        error = failure;
        stats.dropped += queue.size();
        queue.clear();
        stats.queued = 0;
        closing = true;
        not_full.notify_all();
        idle.notify_all();
        return;
      }
      if (queue.empty()) idle.notify_all();
    }
  }

  void Process(const MapperKeyframe& kf) {
    auto t = Clock::now();
    double cpu = ThreadCpuMs();
    cv::Mat sparse;
    if (!kf.landmarks_in_world.empty()) {
      sparse = SparseDepthFromPoints(kf.landmarks_in_world, kf.world_from_cam, camera);
    } else {
      Require(kf.sparse_depth.type() == CV_32FC1 && kf.sparse_depth.rows == camera.height() &&
                  kf.sparse_depth.cols == camera.width(),
              "DenseMapper: keyframe " + std::to_string(kf.id) +
                  " has neither landmarks nor a CV_32F sparse depth image of the camera's size");
      sparse = kf.sparse_depth.clone();
    }
    const size_t far = DropFarSamples(sparse, options.mapping.max_depth_m);
    const bool skip = CountSamples(sparse) < options.min_sparse_samples;
    const double sparse_ms = MsSince(t), sparse_cpu_ms = ThreadCpuMs() - cpu;
    {
      std::lock_guard<std::mutex> lock(mutex);
      stats.far_samples_dropped += far;
      stats.sparse_ms += sparse_ms;
      stats.sparse_cpu_ms += sparse_cpu_ms;
      if (skip) ++stats.skipped_few_samples;
    }
    if (skip) return;
    t = Clock::now();
    cpu = ThreadCpuMs();
    DensePrediction dense = custom_densifier ? custom_densifier(kf, sparse) : predictor->Predict(kf.rgb, sparse);
    const double densify_ms = MsSince(t), densify_cpu_ms = ThreadCpuMs() - cpu;

    t = Clock::now();
    cpu = ThreadCpuMs();
    KeyframeDepth depth;
    depth.camera = camera;
    depth.rgb = kf.rgb;
    depth.depth = dense.depth;
    depth.trusted = dense.trusted;
    if (options.weight_by_confidence) {
      depth.confidence = dense.confidence;
      depth.tsdf_weight = dense.sample_confidence;  // empty from a host densifier: confidence
    }
    size_t map_keyframes = 0;
    {
      std::lock_guard<std::mutex> lock(map_mutex);
      // A pose given to UpdatePoses while this keyframe was being densified.
      auto it = latest_pose.find(kf.id);
      depth.world_from_cam = it != latest_pose.end() ? it->second : kf.world_from_cam;
      auto scale = latest_scale.find(kf.id);
      if (scale != latest_scale.end()) depth.depth_scale = scale->second;
      map.AddKeyframe(kf.id, depth);
      fused_pose[kf.id] = depth.world_from_cam;
      map_keyframes = map.NumKeyframes();
    }
    const double fuse_ms = MsSince(t), fuse_cpu_ms = ThreadCpuMs() - cpu;
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++stats.densified;
      stats.map_keyframes = map_keyframes;
      stats.densify_ms += densify_ms;
      stats.densify_cpu_ms += densify_cpu_ms;
      stats.fuse_ms += fuse_ms;
      stats.fuse_cpu_ms += fuse_cpu_ms;
    }
    if (on_keyframe) {
      DensifiedKeyframe out;
      out.id = kf.id;
      out.sparse = sparse;
      out.depth = dense.depth;
      out.trusted = dense.trusted;
      out.confidence = dense.confidence;
      on_keyframe(kf, out);
    }
  }
};

DenseMapper::DenseMapper(const PinholeCamera& camera, const DenseMapperOptions& options,
                         Densifier densifier, KeyframeCallback on_keyframe) {
  options.Check();
  if (!densifier) options.densify.Check();
  Require(camera.IsValid(), "DenseMapper: the camera has no valid intrinsics");
  impl_ = std::make_unique<Impl>(camera, options, std::move(densifier), std::move(on_keyframe));
  std::future<void> started = impl_->ready.get_future();
  Impl* impl = impl_.get();
  impl_->worker = std::thread([impl] { impl->Run(); });
  try {
    started.get();
  } catch (...) {
    impl_->worker.join();
    throw;
  }
}

DenseMapper::~DenseMapper() {
  if (!impl_) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->closing = true;
  }
  impl_->not_empty.notify_all();
  impl_->not_full.notify_all();
  if (impl_->worker.joinable()) impl_->worker.join();
}

bool DenseMapper::AddKeyframe(MapperKeyframe keyframe) {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mutex);
  m.RethrowError();
  Require(!m.closing, "DenseMapper::AddKeyframe after the mapper stopped");
  ++m.stats.submitted;
  const size_t capacity = static_cast<size_t>(m.options.queue_capacity);
  if (m.queue.size() >= capacity) {
    switch (m.policy) {
      case QueueFullPolicy::kReject:
        ++m.stats.rejected;
        return false;
      case QueueFullPolicy::kDropOldest:
        m.queue.pop_front();
        ++m.stats.dropped;
        break;
      case QueueFullPolicy::kBlock: {
        const auto t = Clock::now();
        m.not_full.wait(lock, [&] { return m.queue.size() < capacity || m.error || m.closing; });
        m.stats.blocked_ms += MsSince(t);
        m.RethrowError();
        Require(!m.closing, "DenseMapper::AddKeyframe after the mapper stopped");
        break;
      }
    }
  }
  m.queue.push_back(std::move(keyframe));
  m.stats.queued = m.queue.size();
  m.stats.max_queued = std::max(m.stats.max_queued, m.queue.size());
  m.not_empty.notify_one();
  return true;
}

void DenseMapper::UpdatePoses(const std::map<int64_t, Eigen::Isometry3d>& world_from_cam,
                              const std::map<int64_t, double>& depth_scale) {
  Impl& m = *impl_;
  for (const auto& [id, scale] : depth_scale) {
    if (!(std::isfinite(scale) && scale > 0))
      throw Error("DenseMapper::UpdatePoses: depth scale of keyframe " + std::to_string(id) +
                  " must be > 0, got " + std::to_string(scale));
  }
  std::unique_lock<std::mutex> lock(m.mutex);
  m.RethrowError();
  // Queued keyframes keep the pose their samples were given with (landmarks
  // project with it); the worker fuses them with latest_pose / latest_scale.
  // The map lock is taken before the queue lock is let go, so a keyframe the
  // worker took meanwhile finds its new pose there; the re-fusion itself
  // (100s of ms) does not hold up AddKeyframe.
  std::unique_lock<std::mutex> map_lock(m.map_mutex);
  lock.unlock();
  for (const auto& [id, pose] : world_from_cam) m.latest_pose[id] = pose;
  for (const auto& [id, scale] : depth_scale) m.latest_scale[id] = scale;
  const bool refuse = m.options.mapping.keep_keyframe_clouds && m.map.NumKeyframes() > 0;
  if (refuse) {
    for (const auto& [id, pose] : world_from_cam) {
      auto it = m.fused_pose.find(id);
      if (it != m.fused_pose.end()) it->second = pose;
    }
    m.map.UpdatePoses(world_from_cam, depth_scale);  // ids not in the map are ignored there
  }
  map_lock.unlock();
  if (refuse) {
    std::lock_guard<std::mutex> stats_lock(m.mutex);
    ++m.stats.pose_updates;
  }
}

void DenseMapper::Flush() {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mutex);
  m.idle.wait(lock, [&] { return (m.queue.empty() && !m.busy) || m.error; });
  m.RethrowError();
}

PointCloud DenseMapper::Map() const {
  std::lock_guard<std::mutex> lock(impl_->map_mutex);
  return impl_->map.Cloud();
}

TriangleMesh DenseMapper::Mesh() const {
  std::lock_guard<std::mutex> lock(impl_->map_mutex);
  return impl_->map.Mesh();
}

MapSnapshot DenseMapper::Snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->map_mutex);
  MapSnapshot s;
  s.cloud = impl_->map.Cloud();
  s.mesh = impl_->map.Mesh();
  s.world_from_cam = impl_->fused_pose;
  return s;
}

MapFiles DenseMapper::Save(const std::string& dir, const MapSaveOptions& options) const {
  const MapSnapshot snapshot = Snapshot();
  RunOutputs outputs(dir, {"map.ply", "mesh.ply", "map_views.png"});
  MapFiles staged = WriteMapFiles(outputs.staging_dir(), snapshot, options);
  outputs.Commit();
  MapFiles files;
  if (!staged.map_ply.empty()) files.map_ply = outputs.FinalPath("map.ply");
  if (!staged.mesh_ply.empty()) files.mesh_ply = outputs.FinalPath("mesh.ply");
  if (!staged.views_png.empty()) files.views_png = outputs.FinalPath("map_views.png");
  return files;
}

void DenseMapper::WritePly(const std::string& path, const PlyWriteOptions& options) const {
  s2d::WritePly(path, Map(), options);
}

void DenseMapper::WriteMeshPly(const std::string& path, const PlyWriteOptions& options) const {
  const MappingConfig& mapping = impl_->options.mapping;
  Require(mapping.fusion == "tsdf" || mapping.mesh,
          path + ": no mesh to write (mapping.fusion = " + mapping.fusion +
              " without mapping.mesh; set mesh: true, or fusion: tsdf)");
  s2d::WritePly(path, Mesh(), options);
}

DenseMapperStats DenseMapper::Stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

const DenseMapperOptions& DenseMapper::options() const { return impl_->options; }

}  // namespace s2d
