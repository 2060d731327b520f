#include "densemap_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <sys/resource.h>
#include <time.h>

#include <Eigen/SVD>
#include <opencv2/imgproc.hpp>

#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/pose.h"
#include "s2d/core/progress.h"
#include "s2d/core/synthetic.h"
#include "s2d/densify/sparse_depth.h"
#include "s2d/mapping/dense_mapper.h"

namespace s2d::app {

PoseSource ParsePoseSource(const std::string& name, const std::string& field) {
  if (name == "vo") return PoseSource::kVo;
  if (name == "gt") return PoseSource::kGt;
  throw Error("densemap." + field + " = '" + name + "': must be 'vo' or 'gt'");
}
LandmarkDepth ParseLandmarkDepth(const std::string& name, const std::string& field) {
  if (name == "vo") return LandmarkDepth::kVo;
  if (name == "gt") return LandmarkDepth::kGt;
  throw Error("densemap." + field + " = '" + name + "': must be 'vo' or 'gt'");
}
const char* Name(PoseSource source) { return source == PoseSource::kVo ? "vo" : "gt"; }
const char* Name(LandmarkDepth source) { return source == LandmarkDepth::kVo ? "vo" : "gt"; }

std::string EvalmapSetting::Name() const {
  return std::string(app::Name(poses)) + "_poses_" + app::Name(landmarks) + "_landmarks";
}

std::vector<EvalmapSetting> CauseSeparationSettings() {
  return {{PoseSource::kVo, LandmarkDepth::kVo},
          {PoseSource::kGt, LandmarkDepth::kVo},
          {PoseSource::kGt, LandmarkDepth::kGt}};
}

void DensemapConfig::Check() const {
  const auto backends = DepthPredictor::AvailableBackends();
  CheckField(backend == "gt" || std::find(backends.begin(), backends.end(), backend) != backends.end(),
             "densemap", "backend", backend, "unknown backend (see s2d densemap --help)");
  CheckField(max_frames >= 0, "densemap", "max_frames", max_frames, "must be >= 0");
  CheckField(pose_source == "vo" || pose_source == "gt", "densemap", "pose_source", pose_source,
             "must be 'vo' or 'gt'");
  CheckField(landmark_depth == "vo" || landmark_depth == "gt", "densemap", "landmark_depth",
             landmark_depth, "must be 'vo' or 'gt'");
  CheckField(min_sparse_samples >= 3, "densemap", "min_sparse_samples", min_sparse_samples,
             "must be >= 3 (a trusted region needs a triangle)");
  CheckField(queue_capacity >= 1, "densemap", "queue_capacity", queue_capacity, "must be >= 1");
  CheckField(preview_every >= 0, "densemap", "preview_every", preview_every, "must be >= 0");
  CheckField(gt_frame_step >= 1, "densemap", "gt_frame_step", gt_frame_step, "must be >= 1");
  CheckField(gt_voxel_size_m > 0, "densemap", "gt_voxel_size_m", gt_voxel_size_m, "must be > 0");
  CheckField(completeness_threshold_m > 0, "densemap", "completeness_threshold_m",
             completeness_threshold_m, "must be > 0");
  CheckField(synth_frames >= 2, "densemap", "synth_frames", synth_frames, "must be >= 2");
  vo.Check();
  mapping.Check();
  DepthPredictorOptions d = densify;
  if (backend != "gt") d.backend = backend;
  d.Check();
}

std::string EnsureDefaultSequence(const std::string& dir, const DensemapConfig& config) {
  const std::string rgb_txt = JoinPath(dir, "rgb.txt");
  if (FileExists(rgb_txt) && FileExists(JoinPath(dir, "groundtruth.txt"))) {
    int lines = 0;
    std::istringstream s(ReadTextFile(rgb_txt));
    for (std::string line; std::getline(s, line);) lines += !line.empty() && line[0] != '#';
    if (lines == config.synth_frames) return dir;
  }
  SynthConfig synth;
  synth.seed = config.synth_seed;
  synth.num_frames = config.synth_frames;
  std::fprintf(stderr, "[densemap] rendering the default synthetic sequence (%d frames, seed %d) into %s\n",
               synth.num_frames, synth.seed, dir.c_str());
  const SynthSummary summary = WriteSyntheticSequence(synth, dir);
  std::fprintf(stderr, "[densemap] rendered %d frames in %.1f s\n", summary.frames, summary.seconds);
  return dir;
}

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// CPU seconds of the calling thread / of the whole process.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Wall and calling-thread CPU time since construction / Restart().
class Stopwatch {
 public:
  Stopwatch() { Restart(); }
  void Restart() {
    wall_ = Clock::now();
    cpu_s_ = ThreadCpuSeconds();
  }
  double WallMs() const { return MsSince(wall_); }
  double CpuMs() const { return 1000 * (ThreadCpuSeconds() - cpu_s_); }

 private:
  Clock::time_point wall_;
  double cpu_s_ = 0;
};

// Per-stage wall time, shared between the tracking and the worker thread.
class Stages {
 public:
  // A stage timed on one thread: its wall time and that thread's CPU time.
  void Add(const std::string& name, const Stopwatch& watch, double extra_ms = 0) {
    const double wall_ms = watch.WallMs() + extra_ms, cpu_ms = watch.CpuMs() + extra_ms;
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = std::find_if(stages_.begin(), stages_.end(),
                           [&](const StageTime& s) { return s.name == name; });
    if (it == stages_.end()) {
      stages_.push_back({name, 0, 0, 0});
      it = stages_.end() - 1;
    }
    it->total_ms += wall_ms;
    it->cpu_ms += cpu_ms;
    ++it->calls;
  }
  // Totals measured elsewhere (DenseMapperStats).
  void AddTotal(const std::string& name, double wall_ms, double cpu_ms, int calls) {
    std::lock_guard<std::mutex> lock(mutex_);
    stages_.push_back({name, wall_ms, calls, cpu_ms});
  }
  std::vector<StageTime> Get() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stages_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<StageTime> stages_;
};

struct Job {
  Keyframe keyframe;
  cv::Mat gt_depth;                          // the frame's GT depth, if any
  std::optional<Eigen::Isometry3d> gt_pose;  // the frame's GT pose, if any
};

// Loads frames ahead on its own thread (decoding PNGs costs about a third of a
// VO step), bounded like the keyframe queue. Frame() of a sequence is guarded by
// `mutex`, which the caller shares for its own reads.
class FramePrefetcher {
 public:
  FramePrefetcher(const RgbdSequence& sequence, size_t count, std::mutex& sequence_mutex)
      : sequence_(sequence), count_(count), sequence_mutex_(sequence_mutex),
        thread_([this] { Run(); }) {}
  ~FramePrefetcher() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  // The next frame in order; rethrows a loading error (naming the file).
  RgbdFrame Next() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return !frames_.empty() || error_; });
    if (frames_.empty()) std::rethrow_exception(error_);
    RgbdFrame f = std::move(frames_.front());
    frames_.pop_front();
    changed_.notify_all();
    return f;
  }

 private:
  void Run() {
    for (size_t i = 0; i < count_; ++i) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return frames_.size() < kAhead || stop_; });
        if (stop_) return;
      }
      RgbdFrame f;
      try {
        std::lock_guard<std::mutex> lock(sequence_mutex_);
        f = sequence_.Frame(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::current_exception();
        changed_.notify_all();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      frames_.push_back(std::move(f));
      changed_.notify_all();
    }
  }
  static constexpr size_t kAhead = 4;
  const RgbdSequence& sequence_;
  size_t count_;
  std::mutex& sequence_mutex_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<RgbdFrame> frames_;
  std::exception_ptr error_;
  bool stop_ = false;
  std::thread thread_;  // last: starts after the members above exist
};

// Sparse samples drawn bigger so that they are visible in a preview.
cv::Mat SparsePreview(const cv::Mat& sparse, double max_m) {
  cv::Mat grown;
  cv::dilate(sparse, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  return ColorizeDepth(grown, 0, max_m);
}

double Percentile99(const cv::Mat& depth) {
  std::vector<float> v;
  for (int r = 0; r < depth.rows; r += 4)
    for (int c = 0; c < depth.cols; c += 4)
      if (depth.at<float>(r, c) > 0) v.push_back(depth.at<float>(r, c));
  if (v.empty()) return 1;
  std::nth_element(v.begin(), v.begin() + v.size() * 99 / 100, v.end());
  return v[v.size() * 99 / 100];
}

// Median of sparse / reference over pixels where both are valid (1 if none).
double MedianRatio(const cv::Mat& sparse, const cv::Mat& reference) {
  std::vector<double> ratios;
  for (int r = 0; r < sparse.rows; ++r) {
    const float* s = sparse.ptr<float>(r);
    const float* g = reference.ptr<float>(r);
    for (int c = 0; c < sparse.cols; ++c)
      if (s[c] > 0 && g[c] > 0) ratios.push_back(s[c] / g[c]);
  }
  if (ratios.empty()) return 1;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return ratios[ratios.size() / 2];
}

// Similarity taking the VO map frame to the GT world from keyframe pose pairs:
// rotation = chordal mean of gt_R * vo_R^T (a short, nearly straight path leaves
// a position-only Umeyama fit free to roll about it), scale = fixed_scale when
// > 0, else fitted to the positions.
Similarity3 AlignMapToGroundTruth(const std::vector<Eigen::Isometry3d>& vo,
                                  const std::vector<Eigen::Isometry3d>& gt, double fixed_scale) {
  Similarity3 sim;
  if (vo.size() < 2) return sim;
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < vo.size(); ++i) sum += gt[i].rotation() * vo[i].rotation().transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  sim.rotation = svd.matrixU() * d * svd.matrixV().transpose();
  Eigen::Vector3d mean_vo = Eigen::Vector3d::Zero(), mean_gt = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < vo.size(); ++i) {
    mean_vo += vo[i].translation();
    mean_gt += gt[i].translation();
  }
  mean_vo /= vo.size();
  mean_gt /= gt.size();
  double num = 0, den = 0;
  for (size_t i = 0; i < vo.size(); ++i) {
    const Eigen::Vector3d a = sim.rotation * (vo[i].translation() - mean_vo);
    num += a.dot(gt[i].translation() - mean_gt);
    den += a.squaredNorm();
  }
  sim.scale = fixed_scale > 0 ? fixed_scale : den > 1e-12 ? num / den : 1.0;
  if (!(sim.scale > 0)) sim.scale = 1.0;
  sim.translation = mean_gt - sim.scale * sim.rotation * mean_vo;
  return sim;
}

// Feeds one run's keyframes to a DenseMapper (its worker thread and bounded
// queue: tracking blocks when it is full, no keyframe is dropped). What mapping
// itself does not know stays here: the evaluation modes' sparse depth (GT poses,
// GT landmark depth), the ideal densifier "gt", and per fused keyframe the
// densify error against GT and the previews.
class KeyframeFeed {
 public:
  // Builds the densifier on the mapper's worker (a missing model throws here).
  KeyframeFeed(const DensemapConfig& config, const PinholeCamera& camera, const std::string& out_dir,
               Stages* stages)
      : config_(config),
        poses_(config.poses()),
        landmarks_(config.landmarks()),
        camera_(camera),
        stages_(stages),
        preview_dir_(JoinPath(out_dir, "keyframes")) {
    MakeDirectories(out_dir);
    if (config.preview_every > 0) MakeDirectories(preview_dir_);
    DenseMapperOptions options;
    options.densify = config.densify;
    options.mapping = config.mapping;
    options.queue_capacity = config.queue_capacity;
    options.when_full = "block";
    options.min_sparse_samples = config.min_sparse_samples;
    options.weight_by_confidence = config.weight_by_confidence;
    DenseMapper::Densifier ideal;
    if (config.backend == "gt") {
      ideal = [this](const MapperKeyframe& kf, const cv::Mat& sparse) { return Ideal(kf, sparse); };
    } else {
      options.densify.backend = config.backend;
      if (config.backend == "cnn" || config.backend == "torchscript") {
        options.densify.model_path = ResolveModelPath(config.model_path);
        if (!FileExists(options.densify.model_path)) {
          throw Error(options.densify.model_path +
                      ": model file not found (the shipped CNN model; train it with `s2d train`, "
                      "pass --model M, or pick a classical fill with --backend delaunay)");
        }
      }
    }
    mapper_ = std::make_unique<DenseMapper>(
        camera, options, std::move(ideal),
        [this](const MapperKeyframe& kf, const DensifiedKeyframe& d) { OnFused(kf, d); });
  }

  // On the tracking thread: hands the keyframe to the mapper (blocks while its
  // queue is full; rethrows an error of its worker).
  void Add(const Job& job) {
    const Keyframe& kf = job.keyframe;
    std::vector<Eigen::Vector3d> points;
    points.reserve(kf.landmarks.size());
    for (const auto& obs : kf.landmarks) points.push_back(obs.point_in_world);
    MapperKeyframe m;
    m.id = kf.frame_index;
    m.rgb = kf.rgb;
    {
      std::lock_guard<std::mutex> lock(truth_mutex_);
      truth_[m.id] = {job.gt_depth, job.gt_pose};
    }
    if (poses_ == PoseSource::kVo && landmarks_ == LandmarkDepth::kVo) {
      // The real pipeline: the mapper projects the landmarks itself.
      m.world_from_cam = kf.world_from_cam;
      m.landmarks_in_world = std::move(points);
      Enqueue(std::move(m));
      return;
    }
    // Evaluation modes: the landmarks project with the VO pose, the depths or
    // the stitching pose come from ground truth.
    const Stopwatch t;
    cv::Mat sparse = SparseDepthFromPoints(points, kf.world_from_cam, camera_);
    const float max_depth = static_cast<float>(config_.mapping.max_depth_m);
    for (int r = 0; r < sparse.rows; ++r) {
      float* z = sparse.ptr<float>(r);
      for (int c = 0; c < sparse.cols; ++c) {
        if (z[c] > max_depth) {
          z[c] = 0;
          ++far_samples_prepared_;
        }
      }
    }
    if (CountSamples(sparse) < config_.min_sparse_samples) {
      stages_->Add("sparse depth (evaluation mode)", t);
      return;
    }
    if (poses_ == PoseSource::kGt && !job.gt_pose)
      throw Error("frame " + std::to_string(kf.frame_index) + " has no ground-truth pose (pose_source gt)");
    // VO map units per metre, measured at the landmarks.
    const double vo_per_gt = job.gt_depth.empty() ? 0.0 : MedianRatio(sparse, job.gt_depth);
    if (!job.gt_depth.empty()) AddRatio(vo_per_gt);
    if (landmarks_ == LandmarkDepth::kVo && vo_per_gt > 0) {
      // Metric poses need metric samples: the keyframe's median GT / VO ratio
      // takes out the VO's scale (and its drift, an error of the trajectory),
      // and what stays is each landmark's depth error beyond it.
      sparse *= 1.0 / vo_per_gt;
    } else if (landmarks_ == LandmarkDepth::kGt) {
      if (job.gt_depth.empty())
        throw Error("frame " + std::to_string(kf.frame_index) +
                    " has no ground-truth depth (landmark_depth gt)");
      // Same pixels, true depth. With VO poses the map is in the VO's units, so
      // the true depth is brought into them with this keyframe's median ratio
      // (a per-keyframe scale, not per landmark: what remains is the error a
      // landmark has beyond the keyframe's scale).
      const float scale = poses_ == PoseSource::kVo ? static_cast<float>(vo_per_gt) : 1.f;
      for (int r = 0; r < sparse.rows; ++r) {
        float* z = sparse.ptr<float>(r);
        const float* g = job.gt_depth.ptr<float>(r);
        for (int c = 0; c < sparse.cols; ++c)
          if (z[c] > 0) z[c] = g[c] > 0 && g[c] * scale <= max_depth ? g[c] * scale : 0.f;
      }
    }
    stages_->Add("sparse depth (evaluation mode)", t);
    m.world_from_cam = poses_ == PoseSource::kGt ? *job.gt_pose : kf.world_from_cam;
    m.sparse_depth = sparse;
    Enqueue(std::move(m));
  }

  // Waits for the queue to drain, then adds the mapper's stage times.
  void Flush() {
    mapper_->Flush();
    const DenseMapperStats s = mapper_->Stats();
    const int sparse_calls = static_cast<int>(s.densified + s.skipped_few_samples);
    stages_->AddTotal("sparse depth", s.sparse_ms, s.sparse_cpu_ms, sparse_calls);
    stages_->AddTotal("densify", s.densify_ms, s.densify_cpu_ms, static_cast<int>(s.densified));
    stages_->AddTotal("mapping", s.fuse_ms, s.fuse_cpu_ms, static_cast<int>(s.densified));
  }

  DenseMapper& mapper() { return *mapper_; }
  // Valid after Flush (the mapper's worker wrote them before it went idle).
  const std::vector<int>& densified() const { return densified_; }
  const std::map<int, Eigen::Isometry3d>& gt_pose_of_keyframe() const { return gt_pose_of_keyframe_; }
  // Median over keyframes of sparse / GT depth (0 = no GT depth seen).
  double MedianSparseToGtRatio() const {
    std::lock_guard<std::mutex> lock(truth_mutex_);
    if (sparse_to_gt_ratios_.empty()) return 0;
    std::vector<double> r = sparse_to_gt_ratios_;
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    return r[r.size() / 2];
  }
  double DensifyMae() const { return abs_error_count_ ? abs_error_sum_ / abs_error_count_ : 0; }
  int FarSamplesDropped() const {
    return far_samples_prepared_ + static_cast<int>(mapper_->Stats().far_samples_dropped);
  }

 private:
  struct Truth {
    cv::Mat depth;                          // the frame's GT depth, if any
    std::optional<Eigen::Isometry3d> pose;  // the frame's GT pose, if any
  };

  void Enqueue(MapperKeyframe m) {
    const Stopwatch t;
    mapper_->AddKeyframe(std::move(m));
    stages_->Add("queue wait (tracking blocked)", t);
  }
  void AddRatio(double ratio) {
    std::lock_guard<std::mutex> lock(truth_mutex_);
    sparse_to_gt_ratios_.push_back(ratio);
  }
  Truth TruthOf(int64_t id, bool erase) {
    std::lock_guard<std::mutex> lock(truth_mutex_);
    auto it = truth_.find(id);
    if (it == truth_.end()) return {};
    Truth t = it->second;
    if (erase) truth_.erase(it);
    return t;
  }

  // The ideal densifier (worker thread): the true depth in the units of the
  // sparse samples (VO's scale: GT depth times the samples' median ratio; with
  // GT poses the map is metric and GT depth stays as it is), with the same
  // trusted region and confidence as a predictor's (DepthPredictor::Predict).
  DensePrediction Ideal(const MapperKeyframe& kf, const cv::Mat& sparse) {
    const cv::Mat gt = TruthOf(kf.id, false).depth;
    Require(!gt.empty(), "frame " + std::to_string(kf.id) + " has no ground-truth depth (backend gt)");
    DensePrediction p;
    p.depth = poses_ == PoseSource::kGt ? gt : gt * MedianRatio(sparse, gt);
    const DepthPredictorOptions& o = config_.densify;
    p.trusted = TrustedRegion(sparse, o.max_distance_to_sample_px);
    p.confidence = DepthConfidence(sparse, o.confidence_distance_px, o.confidence_spread,
                                   o.confidence_window_px);
    p.confidence.setTo(0, p.trusted == 0);
    if (o.min_confidence > 0) p.trusted.setTo(0, p.confidence < o.min_confidence);
    return p;
  }

  // Worker thread, after the keyframe was fused.
  void OnFused(const MapperKeyframe& kf, const DensifiedKeyframe& d) {
    const Truth truth = TruthOf(kf.id, true);
    if (!truth.depth.empty()) {
      if (poses_ == PoseSource::kVo && landmarks_ == LandmarkDepth::kVo)
        AddRatio(MedianRatio(d.sparse, truth.depth));
      for (int r = 0; r < d.depth.rows; r += 2) {
        for (int c = 0; c < d.depth.cols; c += 2) {
          const float g = truth.depth.at<float>(r, c);
          if (g > 0 && d.trusted.at<uint8_t>(r, c)) {
            abs_error_sum_ += std::abs(d.depth.at<float>(r, c) - g);
            ++abs_error_count_;
          }
        }
      }
    }
    densified_.push_back(static_cast<int>(kf.id));
    if (truth.pose) gt_pose_of_keyframe_[static_cast<int>(kf.id)] = *truth.pose;

    if (config_.preview_every > 0 && previews_++ % config_.preview_every == 0) {
      const Stopwatch t;
      char stem[64];
      std::snprintf(stem, sizeof(stem), "%06d", static_cast<int>(kf.id));
      const std::string base = JoinPath(preview_dir_, stem);
      const double max_m = Percentile99(d.depth);
      WriteRgb(base + "_rgb.jpg", kf.rgb);
      WriteImage(base + "_sparse.png", SparsePreview(d.sparse, max_m));
      cv::Mat dense_vis = ColorizeDepth(d.depth, 0, max_m);
      WriteImage(base + "_dense.png", dense_vis);
      cv::Mat trusted_vis = dense_vis * 0.3;
      dense_vis.copyTo(trusted_vis, d.trusted);
      WriteImage(base + "_trusted.png", trusted_vis);
      stages_->Add("previews", t);
    }
  }

  const DensemapConfig& config_;
  PoseSource poses_;
  LandmarkDepth landmarks_;
  PinholeCamera camera_;
  Stages* stages_;
  std::string preview_dir_;
  int far_samples_prepared_ = 0;  // tracking thread
  // Ground truth of the queued keyframes, the ratios: tracking and worker thread.
  mutable std::mutex truth_mutex_;
  std::map<int64_t, Truth> truth_;
  std::vector<double> sparse_to_gt_ratios_;  // per keyframe
  // Worker thread only (read after Flush).
  int previews_ = 0;
  std::map<int, Eigen::Isometry3d> gt_pose_of_keyframe_;  // frame index -> GT pose
  std::vector<int> densified_;                             // frame indices
  double abs_error_sum_ = 0;
  size_t abs_error_count_ = 0;
  // Last: its worker stops (draining the queue) before the members above go.
  std::unique_ptr<DenseMapper> mapper_;
};

// What one VO pass over a sequence leaves behind for stitching and evaluation.
struct VoPass {
  int frames = 0, tracked = 0, lost = 0, initializing = 0;
  int track_calls = 0;
  std::vector<Keyframe> keyframes;  // final (BA-refined) keyframe poses
  std::string scale_source;
  Trajectory trajectory, gt_trajectory;
  DenseMap gt_map;                  // from GT depth + poses (when evaluating)
  double evaluation_ms = 0;         // building gt_map (not in frames/s)
  double evaluation_cpu_s = 0;      // the same in CPU time of the tracking thread
  double tracking_cpu_s = 0;        // tracking thread inside Track()
  double wall_s = 0;
};

MappingConfig GroundTruthMappingConfig(const DensemapConfig& config) {
  MappingConfig m;
  m.voxel_size_m = config.gt_voxel_size_m;
  m.pixel_stride = 2;
  m.keep_keyframe_clouds = false;
  m.max_depth_m = config.mapping.max_depth_m;
  return m;
}

// Tracks the first num_frames frames on this thread; every new keyframe goes,
// with its frame's GT depth and pose, to on_keyframe (also on this thread).
// Stops early when stop() returns true.
void RunVoPass(const RgbdSequence& sequence, const std::string& sequence_path, size_t num_frames,
               const DensemapConfig& config, bool require_depth,
               const std::function<void(Job)>& on_keyframe, const std::function<bool()>& stop,
               bool show_progress, Stages* stages, VoPass* pass) {
  const auto start = Clock::now();
  const PinholeCamera camera = sequence.Camera();
  VisualOdometry vo(camera, config.vo);
  std::mutex sequence_mutex;
  RgbdFrame current;
  int current_index = -1;
  vo.SetKeyframeCallback([&](const Keyframe& kf) {
    Job job;
    job.keyframe = kf;
    if (kf.frame_index == current_index) {
      job.gt_depth = current.depth;
      job.gt_pose = current.world_from_cam;
    } else {
      std::lock_guard<std::mutex> lock(sequence_mutex);
      RgbdFrame f = sequence.Frame(kf.frame_index);
      job.gt_depth = f.depth;
      job.gt_pose = f.world_from_cam;
    }
    if (require_depth && job.gt_depth.empty())
      throw Error(sequence_path + ": frame " + std::to_string(kf.frame_index) + " has no depth");
    on_keyframe(std::move(job));
  });

  std::optional<ProgressBar> bar;
  if (show_progress) bar.emplace("densemap", num_frames);
  FramePrefetcher prefetcher(sequence, num_frames, sequence_mutex);
  for (size_t i = 0; i < num_frames && !stop(); ++i) {
    Stopwatch t;
    current = prefetcher.Next();
    current_index = static_cast<int>(i);
    stages->Add("load frame (wait for prefetch)", t);
    // The paper's scale protocol, as `s2d vo`: metric depth of the first frame
    // only. (Depth on every frame until initialisation took the VO down another
    // path on the default sequence: 30 frames lost at its end.)
    cv::Mat metric_depth;
    if (config.vo.use_first_frame_depth && i == 0) metric_depth = current.depth;
    t.Restart();
    const double cpu = ThreadCpuSeconds();
    const TrackResult r = vo.Track(current.rgb, current.timestamp, metric_depth);
    pass->tracking_cpu_s += ThreadCpuSeconds() - cpu;
    ++pass->track_calls;
    stages->Add("vo (incl. keyframe hand-off)", t);
    ++pass->frames;
    pass->tracked += r.HasPose();
    pass->lost += r.status == TrackStatus::kLost;
    pass->initializing += r.status == TrackStatus::kInitializing;
    if (current.world_from_cam) pass->gt_trajectory.push_back({current.timestamp, *current.world_from_cam});
    if (config.evaluate && !current.depth.empty() && current.world_from_cam &&
        i % config.gt_frame_step == 0) {
      t.Restart();
      const double cpu_gt = ThreadCpuSeconds();
      pass->gt_map.AddKeyframe(static_cast<int64_t>(i),
                               {camera, *current.world_from_cam, current.rgb, current.depth, {}});
      pass->evaluation_ms += t.WallMs();
      pass->evaluation_cpu_s += ThreadCpuSeconds() - cpu_gt;
    }
    if (bar) {
      char extra[96];
      std::snprintf(extra, sizeof(extra), "%s, %zu keyframes", TrackStatusName(r.status),
                    vo.Keyframes().size());
      bar->Update(i + 1, extra);
    }
  }
  if (bar) bar->Finish();
  pass->keyframes = vo.Keyframes();
  pass->scale_source = vo.ScaleSource();
  pass->trajectory = vo.TrajectoryEstimate();
  pass->wall_s = std::chrono::duration<double>(Clock::now() - start).count();
}

// Re-stitches with the final poses, fuses, writes map.ply, trajectory.txt and
// map_views.png, evaluates against GT and writes report.md. `start` is when the
// timed part began; excluded_ms (GT-map building) is taken out of wall_s.
void FinishMap(KeyframeFeed& densifier, const VoPass& pass, const DensemapConfig& config,
               const std::string& out_dir, Clock::time_point start, double cpu_start_s,
               double excluded_ms, double excluded_cpu_s, Stages* stages, DensemapResult* result) {
  result->frames = pass.frames;
  result->tracked = pass.tracked;
  result->lost = pass.lost;
  result->initializing = pass.initializing;
  result->keyframes = static_cast<int>(pass.keyframes.size());
  result->densified_keyframes = static_cast<int>(densifier.densified().size());
  result->far_samples_dropped = densifier.FarSamplesDropped();
  result->scale_source = pass.scale_source;
  result->poses = config.poses();
  result->landmarks = config.landmarks();
  const bool vo_poses = result->poses == PoseSource::kVo;
  std::map<int, Eigen::Isometry3d> final_pose;
  for (const Keyframe& kf : pass.keyframes) final_pose[kf.frame_index] = kf.world_from_cam;
  DenseMapper& map = densifier.mapper();
  if (config.restitch_final_poses && vo_poses && config.mapping.keep_keyframe_clouds) {
    const Stopwatch t;
    std::map<int64_t, Eigen::Isometry3d> poses;
    for (int idx : densifier.densified()) {
      auto it = final_pose.find(idx);
      if (it != final_pose.end()) poses[idx] = it->second;
    }
    map.UpdatePoses(poses);
    stages->Add("re-stitch with final poses", t);
  }
  Stopwatch t;
  const PointCloud cloud = map.Map();
  const TriangleMesh mesh = map.Mesh();
  stages->Add("fuse / filter cloud", t);
  result->map_points = cloud.size();
  result->mesh_triangles = mesh.triangles.size();
  if (cloud.empty()) {
    // An empty map.ply would look like a finished run: nothing is written.
    throw Error("densemap: the map is empty (" + std::to_string(result->densified_keyframes) +
                " of " + std::to_string(result->keyframes) + " keyframes densified, " +
                std::to_string(pass.tracked) + " of " + std::to_string(pass.frames) +
                " frames tracked): nothing written to " + out_dir);
  }

  t.Restart();
  result->trajectory_path = JoinPath(out_dir, "trajectory.txt");
  WriteTumTrajectory(result->trajectory_path, pass.trajectory);
  result->map_path = JoinPath(out_dir, "map.ply");
  PlyWriteOptions ply_options;
  ply_options.binary = !config.ply_ascii;
  WritePly(result->map_path, cloud, ply_options);
  if (config.mapping.fusion == "tsdf") {
    result->mesh_path = JoinPath(out_dir, "mesh.ply");
    WritePly(result->mesh_path, mesh, ply_options);
  }
  const auto& gt_pose_of_keyframe = densifier.gt_pose_of_keyframe();
  MapViewOptions view_options;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& [idx, pose] : final_pose) {
    auto gt = gt_pose_of_keyframe.find(idx);
    const Eigen::Isometry3d& p =
        !vo_poses && gt != gt_pose_of_keyframe.end() ? gt->second : pose;
    up += p.rotation() * Eigen::Vector3d(0, -1, 0);  // camera y points down
    view_options.trajectory.push_back(p.translation());
  }
  view_options.up = up;
  result->views_path = JoinPath(out_dir, "map_views.png");
  WriteImage(result->views_path, RenderMapViews(cloud, view_options));
  stages->Add("write outputs", t);
  result->wall_s = std::chrono::duration<double>(Clock::now() - start).count() - excluded_ms / 1000.0;
  result->frames_per_second = result->wall_s > 0 ? result->frames / result->wall_s : 0;
  result->cpu_s = ProcessCpuSeconds() - cpu_start_s - excluded_cpu_s;
  result->tracking_cpu_s = pass.tracking_cpu_s;
  const double bound_s = std::max(result->tracking_cpu_s, result->cpu_s / 2);
  result->two_core_bound_fps = bound_s > 0 ? result->frames / bound_s : 0;

  // ---- evaluation where ground truth exists ----
  if (config.evaluate && pass.gt_trajectory.size() >= 3) {
    result->has_ground_truth = true;
    if (pass.trajectory.size() >= 3) {
      try {
        result->ate = EvaluateTrajectory(pass.gt_trajectory, pass.trajectory);
      } catch (const Error& e) {
        std::fprintf(stderr, "[densemap] ATE not computed: %s\n", e.what());
      }
    }
    if (!cloud.empty() && pass.gt_map.NumVoxels() > 0) {
      t.Restart();
      Similarity3 map_to_gt;  // identity for GT poses
      if (vo_poses) {
        std::vector<Eigen::Isometry3d> src, dst;
        for (const auto& [idx, gt_pose] : gt_pose_of_keyframe) {
          auto it = final_pose.find(idx);
          if (it == final_pose.end()) continue;
          src.push_back(it->second);
          dst.push_back(gt_pose);
        }
        // Scale: the VO map's own units per metre at its landmarks. A scale fitted
        // to the camera positions is ill-conditioned on a short path (1 cm of
        // position noise over 30 cm is 3 %, i.e. 6 cm at 2 m depth).
        const double ratio = densifier.MedianSparseToGtRatio();
        map_to_gt = AlignMapToGroundTruth(src, dst, ratio > 0 ? 1.0 / ratio : 0.0);
        result->map_scale = map_to_gt.scale;
      }
      PointCloud aligned = cloud;
      for (auto& p : aligned.points) p = map_to_gt(p.cast<double>()).cast<float>();
      result->map_accuracy = EvaluateMap(aligned, pass.gt_map.Cloud(), config.completeness_threshold_m);
      result->has_map_accuracy = true;
      result->densify_mae_m = densifier.DensifyMae();
      stages->Add("evaluation (not in frames/s)", t, excluded_ms);
    }
  }
  result->stages = stages->Get();
  result->report_path = JoinPath(out_dir, "report.md");
  AtomicWriteText(result->report_path, FormatReport(*result, config));
}

struct OpenedSequence {
  std::unique_ptr<RgbdSequence> sequence;
  size_t num_frames = 0;
};

OpenedSequence OpenChecked(const std::string& sequence_path, const DensemapConfig& config,
                           bool needs_depth) {
  OpenedSequence s;
  s.sequence = OpenSequence(sequence_path);
  if (s.sequence->size() == 0) throw Error(sequence_path + ": the sequence has no frames");
  s.num_frames = config.max_frames > 0 ? std::min<size_t>(s.sequence->size(), config.max_frames)
                                       : s.sequence->size();
  Require(s.sequence->Camera().IsValid(), sequence_path + ": the sequence has no valid camera intrinsics");
  if (needs_depth && !s.sequence->HasDepth())
    throw Error(sequence_path + ": --backend gt needs a sequence with ground-truth depth");
  if (config.poses() == PoseSource::kGt && !s.sequence->HasGroundTruthPoses())
    throw Error(sequence_path + ": pose_source gt needs a sequence with ground-truth poses");
  if (config.landmarks() == LandmarkDepth::kGt && !s.sequence->HasDepth())
    throw Error(sequence_path + ": landmark_depth gt needs a sequence with ground-truth depth");
  return s;
}

}  // namespace

DensemapResult RunDensemap(const std::string& sequence_path, const std::string& out_dir,
                           const DensemapConfig& config, bool show_progress) {
  config.Check();
  const auto run_start = Clock::now();
  const double cpu_start = ProcessCpuSeconds();
  const bool use_gt_depth = config.backend == "gt" || config.landmarks() == LandmarkDepth::kGt;
  const OpenedSequence opened = OpenChecked(sequence_path, config, use_gt_depth);
  const RgbdSequence& sequence = *opened.sequence;

  DensemapResult result;
  result.sequence = sequence_path;
  result.backend = config.backend;
  Stages stages;
  // The mapper's worker builds the predictor on its own thread: LibTorch's
  // intra-op thread count (densify.num_threads) goes to OpenMP, whose setting
  // is per calling thread. A missing model fails here, before tracking starts.
  KeyframeFeed feed(config, sequence.Camera(), out_dir, &stages);

  // ---- tracking (this thread); densify + mapping on the mapper's worker ----
  VoPass pass;
  pass.gt_map = DenseMap(GroundTruthMappingConfig(config));
  RunVoPass(
      sequence, sequence_path, opened.num_frames, config, use_gt_depth,
      [&](Job job) { feed.Add(job); }, [] { return false; }, show_progress, &stages, &pass);
  const Stopwatch t;
  feed.Flush();
  stages.Add("drain densify queue", t);

  FinishMap(feed, pass, config, out_dir, run_start, cpu_start, pass.evaluation_ms,
            pass.evaluation_cpu_s, &stages, &result);
  return result;
}

EvalmapResult RunEvalmap(const std::string& sequence_path, const std::string& out_dir,
                         const DensemapConfig& config, const std::vector<std::string>& backends,
                         bool show_progress, const std::vector<EvalmapSetting>& requested) {
  Require(!backends.empty(), "evalmap: no backends given");
  config.Check();
  const std::vector<EvalmapSetting> settings =
      requested.empty() ? std::vector<EvalmapSetting>{{config.poses(), config.landmarks()}}
                        : requested;
  std::vector<DensemapConfig> configs;
  for (const EvalmapSetting& setting : settings) {
    for (const std::string& backend : backends) {
      DensemapConfig c = config;
      c.backend = backend;
      c.pose_source = Name(setting.poses);
      c.landmark_depth = Name(setting.landmarks);
      c.evaluate = true;
      c.Check();
      configs.push_back(c);
    }
  }
  const OpenedSequence opened = OpenChecked(sequence_path, configs.front(), true);
  const RgbdSequence& sequence = *opened.sequence;
  if (!sequence.HasGroundTruthPoses())
    throw Error(sequence_path + ": evalmap needs a sequence with ground-truth poses");

  EvalmapResult result;
  result.sequence = sequence_path;
  result.settings = settings;
  // One VO pass; its keyframes are kept (the images are shared, not copied).
  Stages vo_stages;
  VoPass pass;
  pass.gt_map = DenseMap(GroundTruthMappingConfig(configs.front()));
  std::vector<Job> jobs;
  std::fprintf(stderr, "[evalmap] VO over %zu frames (once, for every backend)\n", opened.num_frames);
  RunVoPass(
      sequence, sequence_path, opened.num_frames, configs.front(), true,
      [&](Job job) { jobs.push_back(std::move(job)); }, [] { return false; }, show_progress,
      &vo_stages, &pass);
  result.frames = pass.frames;
  result.tracked = pass.tracked;
  result.lost = pass.lost;
  result.initializing = pass.initializing;
  result.vo_track_calls = pass.track_calls;
  result.keyframes = static_cast<int>(jobs.size());
  result.vo_wall_s = pass.wall_s - pass.evaluation_ms / 1000.0;
  result.vo_stages = vo_stages.Get();

  for (const DensemapConfig& c : configs) {
    const EvalmapSetting setting{c.poses(), c.landmarks()};
    std::fprintf(stderr, "[evalmap] backend %s (%s poses, %s landmark depth) on %zu keyframes\n",
                 c.backend.c_str(), Name(setting.poses), Name(setting.landmarks), jobs.size());
    const std::string dir = settings.size() > 1 ? JoinPath(JoinPath(out_dir, setting.Name()), c.backend)
                                                : JoinPath(out_dir, c.backend);
    try {
      const auto start = Clock::now();
      const double cpu_start = ProcessCpuSeconds();
      Stages stages;
      KeyframeFeed densifier(c, sequence.Camera(), dir, &stages);
      for (const Job& job : jobs) densifier.Add(job);
      densifier.Flush();
      DensemapResult r;
      r.sequence = sequence_path;
      r.backend = c.backend;
      r.shared_vo_pass = true;
      r.vo_wall_s = result.vo_wall_s;
      FinishMap(densifier, pass, c, dir, start, cpu_start, 0, 0, &stages, &r);
      if (!r.has_map_accuracy) throw Error(sequence_path + ": no ground truth to evaluate the map against");
      result.backends.push_back(std::move(r));
    } catch (const Error& e) {
      std::fprintf(stderr, "[evalmap] %s: %s\n", c.backend.c_str(), e.what());
      result.failures.push_back(c.backend + " (" + setting.Name() + "): " + e.what());
    }
  }
  MakeDirectories(out_dir);
  result.report_path = JoinPath(out_dir, "report.md");
  AtomicWriteText(result.report_path, FormatEvalmapReport(result, config));
  return result;
}

namespace {
double MsPerCall(const std::vector<StageTime>& stages, const std::string& name, bool cpu = false) {
  for (const StageTime& s : stages)
    if (s.name == name && s.calls) return (cpu ? s.cpu_ms : s.total_ms) / s.calls;
  return 0;
}

const DensemapResult* FindRun(const EvalmapResult& r, const std::string& backend, PoseSource poses,
                              LandmarkDepth landmarks) {
  for (const DensemapResult& b : r.backends)
    if (b.backend == backend && b.poses == poses && b.landmarks == landmarks) return &b;
  return nullptr;
}

// Empty unless the result holds the three cause-separation settings.
std::string FormatCauseTable(const EvalmapResult& r) {
  for (const EvalmapSetting& needed : CauseSeparationSettings()) {
    bool found = false;
    for (const EvalmapSetting& have : r.settings)
      found |= have.poses == needed.poses && have.landmarks == needed.landmarks;
    if (!found) return "";
  }
  const DensemapResult* ideal = FindRun(r, "gt", PoseSource::kGt, LandmarkDepth::kGt);
  std::vector<std::string> backends;
  for (const DensemapResult& b : r.backends)
    if (std::find(backends.begin(), backends.end(), b.backend) == backends.end())
      backends.push_back(b.backend);
  std::ostringstream s;
  char line[512];
  s << "\n## Where the map error comes from (accuracy median, m; completeness in brackets)\n\n"
       "A = VO poses + VO landmark depth (the real pipeline), B = GT poses + VO landmark depth "
       "(in metres: each keyframe's median GT / VO ratio at its landmarks takes out the VO's "
       "scale and drift), C = GT poses + GT depth at the VO's landmark pixels. From poses = A - B; from landmark "
       "depth = B - C; from the densifier = C - C(backend gt), the ideal densifier on the same "
       "pixels and trusted region; C(gt) itself is the floor of the evaluation (GT noise, "
       "colour/depth registration, voxels).\n\n"
       "| backend | A | B | C | from poses | from landmark depth | from densifier |\n"
       "|---|---|---|---|---|---|---|\n";
  for (const std::string& backend : backends) {
    const DensemapResult* a = FindRun(r, backend, PoseSource::kVo, LandmarkDepth::kVo);
    const DensemapResult* b = FindRun(r, backend, PoseSource::kGt, LandmarkDepth::kVo);
    const DensemapResult* c = FindRun(r, backend, PoseSource::kGt, LandmarkDepth::kGt);
    const auto cell = [](const DensemapResult* x) -> std::string {
      if (!x) return "failed";
      char t[64];
      std::snprintf(t, sizeof(t), "%.4f (%.1f %%)", x->map_accuracy.median_m,
                    100 * x->map_accuracy.completeness);
      return t;
    };
    const auto diff = [](const DensemapResult* x, const DensemapResult* y) -> std::string {
      if (!x || !y) return "-";
      char t[32];
      std::snprintf(t, sizeof(t), "%+.4f", x->map_accuracy.median_m - y->map_accuracy.median_m);
      return t;
    };
    std::snprintf(line, sizeof(line), "| %s | %s | %s | %s | %s | %s | %s |\n", backend.c_str(),
                  cell(a).c_str(), cell(b).c_str(), cell(c).c_str(), diff(a, b).c_str(),
                  diff(b, c).c_str(), backend == "gt" ? "0 (the reference)" : diff(c, ideal).c_str());
    s << line;
  }
  return s.str();
}

}  // namespace

std::string FormatEvalmapReport(const EvalmapResult& r, const DensemapConfig& config) {
  std::ostringstream s;
  char line[512];
  s << "# s2d evalmap\n\n";
  s << "| item | value |\n|---|---|\n";
  s << "| sequence | " << r.sequence << " |\n";
  std::snprintf(line, sizeof(line),
                "| VO (run once, shared by every backend) | %d frames, %d tracked, %d lost, %d "
                "initialising, %d Track calls, %.2f s |\n",
                r.frames, r.tracked, r.lost, r.initializing, r.vo_track_calls, r.vo_wall_s);
  s << line;
  s << "| keyframes given to every backend | " << r.keyframes << " |\n";
  s << "| fusion | " << config.mapping.fusion << " (voxel " << config.mapping.voxel_size_m << " m";
  if (config.mapping.fusion == "tsdf")
    s << ", truncation " << config.mapping.truncation_m << " m, surface kept where "
      << config.mapping.min_keyframes << " keyframes agree within "
      << config.mapping.consistency_tolerance_m << " m";
  s << ") |\n";
  if (!r.backends.empty() && r.backends.front().has_ground_truth) {
    std::snprintf(line, sizeof(line), "| ATE (Sim(3), RMSE) | %.4f m |\n",
                  r.backends.front().ate.ate_sim3_rmse);
    s << line;
  }
  s << "\n## Per backend (same keyframes)\n\n"
       "| poses | landmark depth | backend | keyframes densified | map points | accuracy median (m) | mean (m) | p90 (m) "
       "| completeness (GT within "
    << config.completeness_threshold_m
    << " m) | depth MAE in trusted region (m) | densify ms/keyframe (CPU) | mapping ms/keyframe (CPU) |\n"
       "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const DensemapResult& b : r.backends) {
    std::snprintf(line, sizeof(line),
                  "| %s | %s | %s | %d | %zu | %.4f | %.4f | %.4f | %.1f %% | %.4f | %.1f (%.1f) | %.1f (%.1f) |\n",
                  Name(b.poses), Name(b.landmarks), b.backend.c_str(), b.densified_keyframes,
                  b.map_points, b.map_accuracy.median_m,
                  b.map_accuracy.mean_m, b.map_accuracy.p90_m, 100 * b.map_accuracy.completeness,
                  b.densify_mae_m, MsPerCall(b.stages, "densify"), MsPerCall(b.stages, "densify", true),
                  MsPerCall(b.stages, "mapping"), MsPerCall(b.stages, "mapping", true));
    s << line;
  }
  for (const std::string& f : r.failures) s << "\nfailed: " << f << "\n";
  s << FormatCauseTable(r);
  s << "\n## VO stages (the single pass)\n\n| stage | total s | calls | ms per call | CPU ms per call |\n|---|---|---|---|---|\n";
  for (const StageTime& st : r.vo_stages) {
    std::snprintf(line, sizeof(line), "| %s | %.2f | %d | %.1f | %.1f |\n", st.name.c_str(),
                  st.total_ms / 1000, st.calls, st.calls ? st.total_ms / st.calls : 0,
                  st.calls ? st.cpu_ms / st.calls : 0);
    s << line;
  }
  s << "\nAccuracy: distance of each map point to the ground-truth surface (GT depth + poses, "
       "every "
    << config.gt_frame_step
    << "-th frame) after aligning the VO map to GT; completeness: fraction of GT points with a "
       "map point within the threshold. Times are per densified keyframe, densification run "
       "after VO on one thread (no competition with tracking); CPU: that thread's CPU time "
       "(LibTorch's extra intra-op threads not included). Per-backend maps and reports: "
       "<backend>/.\n";
  return s.str();
}

std::string FormatReport(const DensemapResult& r, const DensemapConfig& config) {
  std::ostringstream s;
  char line[256];
  s << "# s2d densemap report\n\n";
  s << "| item | value |\n|---|---|\n";
  s << "| sequence | " << r.sequence << " |\n";
  s << "| densify backend | " << r.backend << " |\n";
  s << "| poses for stitching | " << Name(r.poses)
    << (r.poses == PoseSource::kVo && config.restitch_final_poses ? " (final BA-refined keyframe poses)" : "")
    << " |\n";
  s << "| landmark depth | "
    << (r.landmarks == LandmarkDepth::kVo ? "vo (triangulated)" : "gt (GT depth at the VO landmark pixels)")
    << " |\n";
  s << "| scale | " << r.scale_source << " |\n";
  s << "| frames | " << r.frames << " |\n";
  s << "| tracked / lost / initialising | " << r.tracked << " / " << r.lost << " / "
    << r.initializing << " |\n";
  s << "| keyframes (densified) | " << r.keyframes << " (" << r.densified_keyframes << ") |\n";
  s << "| sparse samples beyond max_depth_m (dropped) | " << r.far_samples_dropped << " |\n";
  s << "| map points | " << r.map_points << " (voxel " << config.mapping.voxel_size_m << " m, "
    << config.mapping.fusion << " fusion) |\n";
  if (!r.mesh_path.empty()) s << "| mesh | " << r.mesh_triangles << " triangles (mesh.ply) |\n";
  if (r.shared_vo_pass) {
    std::snprintf(line, sizeof(line),
                  "| wall time | %.2f s densify + mapping of the kept keyframes (VO ran once for "
                  "every backend of s2d evalmap: %.2f s) |\n",
                  r.wall_s, r.vo_wall_s);
  } else {
    std::snprintf(line, sizeof(line), "| wall time | %.2f s (%.1f input frames/s) |\n", r.wall_s,
                  r.frames_per_second);
    s << line;
    std::snprintf(line, sizeof(line),
                  "| CPU time | %.2f s all threads, %.2f s tracking (%.1f ms/frame); 2-core bound "
                  "%.1f input frames/s |\n",
                  r.cpu_s, r.tracking_cpu_s, r.frames ? 1000 * r.tracking_cpu_s / r.frames : 0.0,
                  r.two_core_bound_fps);
  }
  s << line;
  if (r.has_ground_truth) {
    std::snprintf(line, sizeof(line),
                  "| ATE (Sim(3) / SE(3) aligned, RMSE) | %.4f m / %.4f m over %zu poses, scale %.4f |\n",
                  r.ate.ate_sim3_rmse, r.ate.ate_se3_rmse, r.ate.matched_poses, r.ate.sim3_scale);
    s << line;
  }
  if (r.has_map_accuracy) {
    const MapAccuracy& a = r.map_accuracy;
    std::snprintf(line, sizeof(line),
                  "| map accuracy (to GT surface) | median %.4f m, mean %.4f m, p90 %.4f m |\n",
                  a.median_m, a.mean_m, a.p90_m);
    s << line;
    std::snprintf(line, sizeof(line), "| map completeness | %.1f %% of %zu GT points within %.2f m |\n",
                  100 * a.completeness, a.gt_points, a.threshold_m);
    s << line;
    std::snprintf(line, sizeof(line), "| densified depth MAE in trusted region | %.4f m |\n",
                  r.densify_mae_m);
    s << line;
    std::snprintf(line, sizeof(line),
                  "| map alignment | rotation + translation from keyframe poses, scale %.4f "
                  "(GT m per map unit, from GT depth at the landmarks) |\n",
                  r.map_scale);
    s << line;
  }
  s << "\n## Time per stage\n\n| stage | total s | calls | ms per call | CPU ms per call |\n|---|---|---|---|---|\n";
  for (const StageTime& st : r.stages) {
    std::snprintf(line, sizeof(line), "| %s | %.2f | %d | %.1f | %.1f |\n", st.name.c_str(),
                  st.total_ms / 1000, st.calls, st.calls ? st.total_ms / st.calls : 0,
                  st.calls ? st.cpu_ms / st.calls : 0);
    s << line;
  }
  if (r.shared_vo_pass)
    s << "\nVO ran once (s2d evalmap); this backend densified and mapped its kept keyframes on "
         "one thread after it. The map";
  else
    s << "\nVO runs on the calling thread; sparse depth, densification and mapping run on one "
         "worker thread fed through a bounded queue (tracking blocks when it is full, no keyframe "
         "is dropped). The map";
  s << " is re-fused at the end with the keyframe poses after local bundle "
       "adjustment. CPU ms: CPU time of the thread that ran the stage (wall minus waiting for a core; LibTorch's extra intra-op threads not included).\n\nFiles: map.ply, trajectory.txt (TUM), map_views.png, keyframes/.\n";
  return s.str();
}

}  // namespace s2d::app
