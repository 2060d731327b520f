#pragma once
// What the files of the densemap pipeline share (apps only): stage timing, the
// keyframe job the VO hands over, and the evaluation modes (densemap_eval.cc),
// which know ground truth and so stay out of the DenseMapper library.
#include <algorithm>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "densemap_pipeline.h"
#include "s2d/core/camera.h"
#include "s2d/core/metrics.h"
#include "s2d/core/timing.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/mapping/dense_mapper.h"
#include "s2d/vo/visual_odometry.h"

namespace s2d::app::internal {

// Wall and calling-thread CPU time since construction / Restart().
class Stopwatch {
 public:
  Stopwatch() { Restart(); }
  void Restart() {
    wall_ = SteadyClock::now();
    cpu_ms_ = ThreadCpuMs();
  }
  double WallMs() const { return MsSince(wall_); }
  double CpuMs() const { return ThreadCpuMs() - cpu_ms_; }

 private:
  SteadyClock::time_point wall_;
  double cpu_ms_ = 0;
};

// Per-stage times, shared between the tracking and the mapper's worker thread.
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

// A VO keyframe with its frame's ground truth (for the evaluation modes).
struct Job {
  Keyframe keyframe;
  cv::Mat gt_depth;                          // the frame's GT depth, if any
  std::optional<Eigen::Isometry3d> gt_pose;  // the frame's GT pose, if any
};

// ---- evaluation (densemap_eval.cc) ----

// Median of sparse / reference over pixels where both are valid (1 if none).
double MedianRatio(const cv::Mat& sparse, const cv::Mat& reference);

// Similarity taking the VO map frame to the GT world from keyframe pose pairs:
// rotation = chordal mean of gt_R * vo_R^T (a short, nearly straight path leaves
// a position-only Umeyama fit free to roll about it), scale = fixed_scale when
// > 0, else fitted to the positions.
Similarity3 AlignMapToGroundTruth(const std::vector<Eigen::Isometry3d>& vo,
                                  const std::vector<Eigen::Isometry3d>& gt, double fixed_scale);

// Takes out of kf the young landmarks (num_keyframes 2: seen by only the pair
// they were triangulated from) that agree with none of their
// isolated_landmark_neighbours nearest landmarks in the image (IsolatedSamples):
// almost always wrong triangulations, which every fill would spread over their
// neighbourhood. A lone landmark seen by more keyframes, or from measured
// depth, stays (a far surface through a gap). Returns how many went.
int DropIsolatedYoungLandmarks(Keyframe* kf, const DensemapConfig& config);

// Takes out of kf the landmarks seen under less parallax than min_parallax_deg
// (LandmarkObservation::parallax_deg; not those from measured depth): their
// depth is the least certain. <= 0: none. Returns how many went.
int DropLowParallaxLandmarks(Keyframe* kf, double min_parallax_deg);

// The sparse depth of an evaluation mode (GT poses and/or GT landmark depth):
// the VO landmarks projected with the VO pose, samples beyond max_depth_m
// dropped (counted in *far), then brought to metres (GT poses) or replaced by
// GT depth at the same pixels (GT landmarks; perturbed as landmark_noise and
// landmark_outliers say). *vo_per_gt: the keyframe's VO
// units per metre at its landmarks (0 without GT depth). Empty when fewer than
// min_samples remain. Throws s2d::Error when the ground truth it needs is missing.
cv::Mat EvaluationSparseDepth(const Job& job, const PinholeCamera& camera,
                              const DensemapConfig& config, size_t* far, double* vo_per_gt);

// Multiplies each sample of `sparse` by 1 + N(0, noise) (at least 0.5), then
// moves an `outliers` share of them 10-40 % nearer or farther (half each).
// The random draws are seeded by `seed` alone, so a keyframe gets the same
// perturbation in every run.
void PerturbSamples(double noise, double outliers, uint32_t seed, cv::Mat* sparse);

// The ideal densifier (backend gt): the true depth in the units of the sparse
// samples (the VO's scale: GT depth times the samples' median ratio; with GT
// poses the map is metric and GT depth stays as it is), with the trusted region
// and confidence a predictor would give (DepthPredictor::Predict).
DensePrediction IdealPrediction(const cv::Mat& gt_depth, const cv::Mat& sparse, PoseSource poses,
                                const DepthPredictorOptions& options);

// Adds |dense - gt| over trusted pixels with GT depth (every 2nd pixel) to *sum, *count.
void AddDensifyError(const DensifiedKeyframe& d, const cv::Mat& gt_depth, double* sum,
                     size_t* count);

// ---- reports and previews (densemap_report.cc) ----

// base_rgb.jpg, base_sparse.png, base_dense.png, base_trusted.png of one keyframe.
void WriteKeyframePreviews(const std::string& base, const cv::Mat& rgb, const DensifiedKeyframe& d);

}  // namespace s2d::app::internal
