#include "densemap_pipeline.h"

// `s2d densemap` and `s2d evalmap` as clients of s2d::DenseMapper: the VO
// drives it, the evaluation modes feed it ground truth, and the run's files
// are one unit (RunOutputs). Densification, the queue, fusion, re-stitching and
// the map files are the library's (mapping/dense_mapper.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>

#include "commands.h"
#include "densemap_internal.h"
#include "frame_prefetcher.h"
#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/pose.h"
#include "s2d/core/progress.h"
#include "s2d/core/synthetic.h"
#include "s2d/densify/sparse_depth.h"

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
  std::string name =
      std::string(app::Name(poses)) + "_poses_" + app::Name(landmarks) + "_landmarks";
  if (min_confidence >= 0) {
    char value[32];
    std::snprintf(value, sizeof(value), "%g", min_confidence);
    name += std::string("_min_confidence_") + value;
  }
  return name;
}

std::vector<double> ConfidenceThresholds(const std::vector<EvalmapSetting>& settings) {
  std::vector<double> out;
  for (const EvalmapSetting& s : settings)
    if (s.min_confidence >= 0 && std::find(out.begin(), out.end(), s.min_confidence) == out.end())
      out.push_back(s.min_confidence);
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<EvalmapSetting> WithMinConfidences(const std::vector<EvalmapSetting>& settings,
                                               const std::vector<double>& thresholds) {
  if (thresholds.empty()) return settings;
  std::vector<EvalmapSetting> out;
  for (double t : thresholds) {
    for (EvalmapSetting s : settings) {
      s.min_confidence = t;
      out.push_back(s);
    }
  }
  return out;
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
  ParseSequenceOptions("", camera, register_depth);  // throws naming the option and the item
  CheckField(pose_source == "vo" || pose_source == "gt", "densemap", "pose_source", pose_source,
             "must be 'vo' or 'gt'");
  CheckField(landmark_depth == "vo" || landmark_depth == "gt", "densemap", "landmark_depth",
             landmark_depth, "must be 'vo' or 'gt'");
  CheckField(landmark_noise >= 0 && landmark_noise <= 0.5, "densemap", "landmark_noise",
             landmark_noise, "must be in [0, 0.5] (a relative sigma)");
  CheckField(landmark_outliers >= 0 && landmark_outliers <= 1, "densemap", "landmark_outliers",
             landmark_outliers, "must be in [0, 1] (a share of the samples)");
  CheckField(min_sparse_samples >= 3, "densemap", "min_sparse_samples", min_sparse_samples,
             "must be >= 3 (a trusted region needs a triangle)");
  CheckField(isolated_landmark_neighbours >= 0, "densemap", "isolated_landmark_neighbours",
             isolated_landmark_neighbours, "must be >= 0 (0 = off)");
  CheckField(isolated_landmark_tolerance > 0, "densemap", "isolated_landmark_tolerance",
             isolated_landmark_tolerance, "must be > 0");
  CheckField(queue_capacity >= 1, "densemap", "queue_capacity", queue_capacity, "must be >= 1");
  CheckField(preview_every >= 0, "densemap", "preview_every", preview_every, "must be >= 0");
  CheckField(gt_frame_step >= 1, "densemap", "gt_frame_step", gt_frame_step, "must be >= 1");
  CheckField(gt_voxel_size_m > 0, "densemap", "gt_voxel_size_m", gt_voxel_size_m, "must be > 0");
  CheckField(gt_max_depth_m > 0 && std::isfinite(gt_max_depth_m), "densemap", "gt_max_depth_m",
             gt_max_depth_m, "must be > 0");
  CheckField(completeness_threshold_m > 0, "densemap", "completeness_threshold_m",
             completeness_threshold_m, "must be > 0");
  CheckField(synth_frames >= 2, "densemap", "synth_frames", synth_frames, "must be >= 2");
  vo.Check();
  mapping.Check();
  DepthPredictorOptions d = densify;
  if (backend != "gt") d.backend = backend;
  d.Check();
}

void DensemapConfig::CheckPerturbationApplies(bool separating_causes) const {
  if ((landmark_noise > 0 || landmark_outliers > 0) && !separating_causes && landmark_depth != "gt")
    throw Error(
        "landmark_noise / landmark_outliers perturb ground-truth samples: use them with "
        "landmark_depth gt (evalmap --landmarks gt) or evalmap --causes; the VO's landmarks are "
        "left as they are");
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

namespace internal {

int DropIsolatedYoungLandmarks(Keyframe* kf, const DensemapConfig& config) {
  if (config.isolated_landmark_neighbours <= 0) return 0;
  const Eigen::Isometry3d cam_from_world = kf->world_from_cam.inverse();
  std::vector<size_t> index;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  for (size_t i = 0; i < kf->landmarks.size(); ++i) {
    const LandmarkObservation& o = kf->landmarks[i];
    const double z = (cam_from_world * o.point_in_world).z();
    if (!(z > 0)) continue;
    index.push_back(i);
    pixels.push_back(o.pixel);
    depths.push_back(z);
  }
  const std::vector<bool> isolated = IsolatedSamples(
      pixels, depths, config.isolated_landmark_neighbours, config.isolated_landmark_tolerance);
  std::vector<bool> drop(kf->landmarks.size(), false);
  for (size_t j = 0; j < index.size(); ++j) {
    const LandmarkObservation& o = kf->landmarks[index[j]];
    drop[index[j]] = isolated[j] && o.num_keyframes == 2 && !o.from_measured_depth;
  }
  std::vector<LandmarkObservation> kept;
  for (size_t i = 0; i < drop.size(); ++i)
    if (!drop[i]) kept.push_back(kf->landmarks[i]);
  const int dropped = static_cast<int>(kf->landmarks.size() - kept.size());
  kf->landmarks = std::move(kept);
  return dropped;
}

int DropLowParallaxLandmarks(Keyframe* kf, double min_parallax_deg) {
  if (min_parallax_deg <= 0) return 0;
  std::vector<LandmarkObservation>& l = kf->landmarks;
  const size_t before = l.size();
  l.erase(std::remove_if(l.begin(), l.end(),
                         [&](const LandmarkObservation& o) {
                           return !o.from_measured_depth && o.parallax_deg < min_parallax_deg;
                         }),
          l.end());
  return static_cast<int>(before - l.size());
}

}  // namespace internal

namespace {

using internal::Job;
using internal::Stages;
using internal::Stopwatch;
using Clock = SteadyClock;
double ThreadCpuSeconds() { return ThreadCpuMs() / 1000; }
double ProcessCpuSeconds() { return ProcessCpuMs() / 1000; }

// What `s2d densemap` writes into its folder (RunOutputs replaces all of them).
const std::vector<std::string> kDensemapOutputs = {"trajectory.txt", "map.ply",   "mesh.ply",
                                                   "map_views.png",  "report.md", "keyframes/"};

// Feeds one run's keyframes to a DenseMapper (tracking blocks while its queue
// is full, no keyframe is dropped). What the library does not know stays here:
// the evaluation modes' sparse depth, the ideal densifier "gt", and per fused
// keyframe the densify error against ground truth and the previews.
class KeyframeFeed {
 public:
  // Builds the densifier on the mapper's worker (a missing model throws here).
  // Previews go to preview_dir (a staging folder of the run's outputs).
  KeyframeFeed(const DensemapConfig& config, const PinholeCamera& camera,
               const std::string& preview_dir, Stages* stages)
      : config_(config),
        poses_(config.poses()),
        landmarks_(config.landmarks()),
        camera_(camera),
        stages_(stages),
        preview_dir_(preview_dir) {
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
      ideal = [this](const MapperKeyframe& kf, const cv::Mat& sparse) {
        const cv::Mat gt = TruthOf(kf.id, false).depth;
        Require(!gt.empty(), "frame " + std::to_string(kf.id) + " has no ground-truth depth (backend gt)");
        return internal::IdealPrediction(gt, sparse, poses_, config_.densify);
      };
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
  void Add(Job job) {
    isolated_landmarks_dropped_ += internal::DropIsolatedYoungLandmarks(&job.keyframe, config_);
    low_parallax_landmarks_dropped_ +=
        internal::DropLowParallaxLandmarks(&job.keyframe, config_.min_landmark_parallax_deg);
    const Keyframe& kf = job.keyframe;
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
      m.landmarks_in_world.reserve(kf.landmarks.size());
      for (const auto& obs : kf.landmarks) m.landmarks_in_world.push_back(obs.point_in_world);
      Enqueue(std::move(m));
      return;
    }
    // Evaluation modes: the landmarks project with the VO pose, the depths or
    // the stitching pose come from ground truth.
    const Stopwatch t;
    double vo_per_gt = 0;
    m.sparse_depth = internal::EvaluationSparseDepth(job, camera_, config_, &far_samples_prepared_, &vo_per_gt);
    if (!m.sparse_depth.empty() && !job.gt_depth.empty()) AddRatio(vo_per_gt);
    stages_->Add("sparse depth (evaluation mode)", t);
    if (m.sparse_depth.empty()) return;  // too few samples
    m.world_from_cam = poses_ == PoseSource::kGt ? *job.gt_pose : kf.world_from_cam;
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
  size_t densified() const { return densified_; }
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
  int IsolatedLandmarksDropped() const { return isolated_landmarks_dropped_; }
  int LowParallaxLandmarksDropped() const { return low_parallax_landmarks_dropped_; }
  int FarSamplesDropped() const {
    return static_cast<int>(far_samples_prepared_ + mapper_->Stats().far_samples_dropped);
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

  // Worker thread, after the keyframe was fused.
  void OnFused(const MapperKeyframe& kf, const DensifiedKeyframe& d) {
    const Truth truth = TruthOf(kf.id, true);
    if (!truth.depth.empty()) {
      if (poses_ == PoseSource::kVo && landmarks_ == LandmarkDepth::kVo)
        AddRatio(internal::MedianRatio(d.sparse, truth.depth));
      internal::AddDensifyError(d, truth.depth, &abs_error_sum_, &abs_error_count_);
    }
    ++densified_;
    if (truth.pose) gt_pose_of_keyframe_[static_cast<int>(kf.id)] = *truth.pose;
    if (config_.preview_every > 0 && previews_++ % config_.preview_every == 0) {
      const Stopwatch t;
      char stem[64];
      std::snprintf(stem, sizeof(stem), "%06d", static_cast<int>(kf.id));
      internal::WriteKeyframePreviews(JoinPath(preview_dir_, stem), kf.rgb, d);
      stages_->Add("previews", t);
    }
  }

  const DensemapConfig& config_;
  PoseSource poses_;
  LandmarkDepth landmarks_;
  PinholeCamera camera_;
  Stages* stages_;
  std::string preview_dir_;
  size_t far_samples_prepared_ = 0;  // tracking thread
  int isolated_landmarks_dropped_ = 0;  // tracking thread
  int low_parallax_landmarks_dropped_ = 0;  // tracking thread
  // Ground truth of the queued keyframes, the ratios: tracking and worker thread.
  mutable std::mutex truth_mutex_;
  std::map<int64_t, Truth> truth_;
  std::vector<double> sparse_to_gt_ratios_;  // per keyframe
  // Worker thread only (read after Flush).
  int previews_ = 0;
  std::map<int, Eigen::Isometry3d> gt_pose_of_keyframe_;  // frame index -> GT pose
  size_t densified_ = 0;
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
  m.max_depth_m = config.gt_max_depth_m;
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
  size_t keyframes = 0;  // for the progress line (Keyframes() copies the whole map)
  vo.SetKeyframeCallback([&](const Keyframe& kf) {
    ++keyframes;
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
    // only, unless vo.use_every_frame_depth asks for RGB-D odometry.
    cv::Mat metric_depth;
    if (config.vo.PassesDepthOf(i)) metric_depth = current.depth;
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
                    keyframes);
      bar->Update(i + 1, extra);
    }
  }
  if (bar) bar->Finish();
  if (config.vo.final_global_ba) {
    const Stopwatch t;
    vo.GlobalBundleAdjust();
    stages->Add("final global BA", t);
  }
  pass->keyframes = vo.Keyframes();
  pass->scale_source = vo.ScaleSource();
  pass->trajectory = vo.TrajectoryEstimate();
  pass->wall_s = std::chrono::duration<double>(Clock::now() - start).count();
}

// Re-stitches with the final poses, writes trajectory.txt and the map files
// (DenseMapper: map.ply, mesh.ply, map_views.png) into `staging`, evaluates
// against GT and writes report.md there; result paths name `final_dir`, where
// the caller's RunOutputs puts them. `start` is when the timed part began;
// excluded_ms (GT-map building) is taken out of wall_s.
void FinishMap(KeyframeFeed& feed, const VoPass& pass, const DensemapConfig& config,
               const std::string& staging, const std::string& final_dir, Clock::time_point start,
               double cpu_start_s, double excluded_ms, double excluded_cpu_s, Stages* stages,
               DensemapResult* result) {
  result->frames = pass.frames;
  result->tracked = pass.tracked;
  result->lost = pass.lost;
  result->initializing = pass.initializing;
  result->keyframes = static_cast<int>(pass.keyframes.size());
  result->densified_keyframes = static_cast<int>(feed.densified());
  result->far_samples_dropped = feed.FarSamplesDropped();
  result->isolated_landmarks_dropped = feed.IsolatedLandmarksDropped();
  result->low_parallax_landmarks_dropped = feed.LowParallaxLandmarksDropped();
  result->scale_source = pass.scale_source;
  result->poses = config.poses();
  result->landmarks = config.landmarks();
  result->min_confidence = config.densify.min_confidence;
  const bool vo_poses = result->poses == PoseSource::kVo;
  std::map<int64_t, Eigen::Isometry3d> final_pose;
  std::map<int64_t, double> final_scale;  // loop closures' scale corrections
  for (const Keyframe& kf : pass.keyframes) {
    final_pose[kf.frame_index] = kf.world_from_cam;
    if (kf.depth_scale != 1) final_scale[kf.frame_index] = kf.depth_scale;
  }
  DenseMapper& mapper = feed.mapper();
  if (config.restitch_final_poses && vo_poses && config.mapping.keep_keyframe_clouds) {
    const Stopwatch t;
    mapper.UpdatePoses(final_pose, final_scale);  // the mapper re-fuses the keyframes it holds
    stages->Add("re-stitch with final poses", t);
  }
  Stopwatch t;
  const MapSnapshot snapshot = mapper.Snapshot();
  stages->Add("fuse / filter cloud", t);
  const PointCloud& cloud = snapshot.cloud;
  result->map_points = cloud.size();
  result->mesh_triangles = snapshot.mesh.triangles.size();
  if (cloud.empty()) {
    // An empty map.ply would look like a finished run: nothing is written.
    throw Error("densemap: the map is empty (" + std::to_string(result->densified_keyframes) +
                " of " + std::to_string(result->keyframes) + " keyframes densified, " +
                std::to_string(pass.tracked) + " of " + std::to_string(pass.frames) +
                " frames tracked): nothing written to " + final_dir);
  }

  t.Restart();
  WriteTumTrajectory(JoinPath(staging, "trajectory.txt"), pass.trajectory);
  result->trajectory_path = JoinPath(final_dir, "trajectory.txt");
  MapSaveOptions save;
  save.ply.binary = !config.ply_ascii;
  const MapFiles files = WriteMapFiles(staging, snapshot, save);
  result->map_path = JoinPath(final_dir, "map.ply");
  if (!files.mesh_ply.empty()) result->mesh_path = JoinPath(final_dir, "mesh.ply");
  result->views_path = JoinPath(final_dir, "map_views.png");
  stages->Add("write outputs", t);
  result->wall_s = std::chrono::duration<double>(Clock::now() - start).count() - excluded_ms / 1000.0;
  result->frames_per_second = result->wall_s > 0 ? result->frames / result->wall_s : 0;
  result->cpu_s = ProcessCpuSeconds() - cpu_start_s - excluded_cpu_s;
  result->tracking_cpu_s = pass.tracking_cpu_s;
  const double bound_s = std::max(result->tracking_cpu_s, result->cpu_s / 2);
  result->two_core_bound_fps = bound_s > 0 ? result->frames / bound_s : 0;

  // ---- evaluation where ground truth exists ----
  if (config.evaluate && pass.gt_trajectory.size() >= 3) {
    if (pass.trajectory.size() >= 3) {
      try {
        result->ate = EvaluateTrajectory(pass.gt_trajectory, pass.trajectory);
      } catch (const Error& e) {
        std::fprintf(stderr, "[densemap] ATE not computed: %s\n", e.what());
      }
    }
    if (pass.gt_map.NumVoxels() > 0) {
      t.Restart();
      Similarity3 map_to_gt;  // identity for GT poses
      if (vo_poses) {
        std::vector<Eigen::Isometry3d> src, dst;
        for (const auto& [idx, gt_pose] : feed.gt_pose_of_keyframe()) {
          auto it = final_pose.find(idx);
          if (it == final_pose.end()) continue;
          src.push_back(it->second);
          dst.push_back(gt_pose);
        }
        // Scale: the VO map's own units per metre at its landmarks. A scale fitted
        // to the camera positions is ill-conditioned on a short path (1 cm of
        // position noise over 30 cm is 3 %, i.e. 6 cm at 2 m depth).
        const double ratio = feed.MedianSparseToGtRatio();
        map_to_gt = internal::AlignMapToGroundTruth(src, dst, ratio > 0 ? 1.0 / ratio : 0.0);
        result->map_scale = map_to_gt.scale;
      }
      PointCloud aligned = cloud;
      for (auto& p : aligned.points) p = map_to_gt(p.cast<double>()).cast<float>();
      result->map_accuracy = EvaluateMap(aligned, pass.gt_map.Cloud(), config.completeness_threshold_m);
      if (!snapshot.mesh.empty()) {
        PointCloud vertices;
        for (const Eigen::Vector3f& p : snapshot.mesh.vertices)
          vertices.points.push_back(map_to_gt(p.cast<double>()).cast<float>());
        result->mesh_accuracy =
            EvaluateMap(vertices, pass.gt_map.Cloud(), config.completeness_threshold_m);
      }
      result->densify_mae_m = feed.DensifyMae();
      stages->Add("evaluation (not in frames/s)", t, excluded_ms);
    }
  }
  result->stages = stages->Get();
  result->report_path = JoinPath(final_dir, "report.md");
  AtomicWriteText(JoinPath(staging, "report.md"), FormatReport(*result, config));
}

struct OpenedSequence {
  std::unique_ptr<RgbdSequence> sequence;
  size_t num_frames = 0;
};

OpenedSequence OpenChecked(const std::string& sequence_path, const DensemapConfig& config,
                           bool needs_depth) {
  OpenedSequence s;
  s.sequence =
      OpenSequence(sequence_path, ParseSequenceOptions("", config.camera, config.register_depth));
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
  // Everything lands in out_dir at the end, as one unit; an unwritable out_dir
  // fails here, before any work.
  RunOutputs outputs(out_dir, kDensemapOutputs);
  // The mapper's worker builds the predictor on its own thread: LibTorch's
  // intra-op thread count (densify.num_threads) goes to OpenMP, whose setting
  // is per calling thread. A missing model fails here, before tracking starts.
  KeyframeFeed feed(config, sequence.Camera(), JoinPath(outputs.staging_dir(), "keyframes"), &stages);

  // ---- tracking (this thread); densify + mapping on the mapper's worker ----
  VoPass pass;
  pass.gt_map = DenseMap(GroundTruthMappingConfig(config));
  RunVoPass(
      sequence, sequence_path, opened.num_frames, config, use_gt_depth,
      [&](Job job) { feed.Add(std::move(job)); }, [] { return false; }, show_progress, &stages,
      &pass);
  const Stopwatch t;
  feed.Flush();
  stages.Add("drain densify queue", t);

  FinishMap(feed, pass, config, outputs.staging_dir(), outputs.dir(), run_start, cpu_start,
            pass.evaluation_ms, pass.evaluation_cpu_s, &stages, &result);
  outputs.Commit();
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
      if (setting.min_confidence >= 0) c.densify.min_confidence = setting.min_confidence;
      c.evaluate = true;
      c.Check();
      configs.push_back(c);
    }
  }
  const OpenedSequence opened = OpenChecked(sequence_path, configs.front(), true);
  const RgbdSequence& sequence = *opened.sequence;
  if (!sequence.HasGroundTruthPoses())
    throw Error(sequence_path + ": evalmap needs a sequence with ground-truth poses");

  // One unit: report.md (+ the confidence curve) and a folder per setting and
  // backend (EvalmapSetting::Name).
  const bool curve = ConfidenceThresholds(settings).size() > 1;
  std::vector<std::string> owned = {"report.md"};
  if (curve) owned.push_back(kConfidenceCurveFile);
  const auto setting_of = [&](const DensemapConfig& c) {
    EvalmapSetting setting{c.poses(), c.landmarks()};
    if (curve) setting.min_confidence = c.densify.min_confidence;
    return setting;
  };
  const auto folder_of = [&](const DensemapConfig& c) {
    return settings.size() > 1 ? setting_of(c).Name() + "/" + c.backend : c.backend;
  };
  for (const DensemapConfig& c : configs) owned.push_back(folder_of(c) + "/");
  RunOutputs outputs(out_dir, owned);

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
    const EvalmapSetting setting = setting_of(c);
    std::fprintf(stderr,
                 "[evalmap] backend %s (%s poses, %s landmark depth, min_confidence %g) on %zu "
                 "keyframes\n",
                 c.backend.c_str(), Name(setting.poses), Name(setting.landmarks),
                 c.densify.min_confidence, jobs.size());
    const std::string staging = JoinPath(outputs.staging_dir(), folder_of(c));
    try {
      const auto start = Clock::now();
      const double cpu_start = ProcessCpuSeconds();
      Stages stages;
      MakeDirectories(staging);
      KeyframeFeed densifier(c, sequence.Camera(), JoinPath(staging, "keyframes"), &stages);
      for (const Job& job : jobs) densifier.Add(job);
      densifier.Flush();
      DensemapResult r;
      r.sequence = sequence_path;
      r.backend = c.backend;
      r.shared_vo_pass = true;
      r.vo_wall_s = result.vo_wall_s;
      FinishMap(densifier, pass, c, staging, outputs.FinalPath(folder_of(c)), start, cpu_start, 0, 0,
                &stages, &r);
      if (!r.map_accuracy) throw Error(sequence_path + ": no ground truth to evaluate the map against");
      result.backends.push_back(std::move(r));
    } catch (const Error& e) {
      // A failed backend leaves no folder (its report line says why).
      std::error_code ec;
      std::filesystem::remove_all(staging, ec);
      std::fprintf(stderr, "[evalmap] %s: %s\n", c.backend.c_str(), e.what());
      result.failures.push_back(c.backend + " (" + setting.Name() + "): " + e.what());
    }
  }
  result.report_path = outputs.FinalPath("report.md");
  AtomicWriteText(outputs.Path("report.md"), FormatEvalmapReport(result, config));
  if (curve) {
    WriteConfidenceCurve(result, outputs.Path(kConfidenceCurveFile));
    result.curve_path = outputs.FinalPath(kConfidenceCurveFile);
  }
  outputs.Commit();
  return result;
}

}  // namespace s2d::app
