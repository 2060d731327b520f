#pragma once
// Depth metrics as the paper (Ma & Karaman 2018, Sec. IV-C) and trajectory metrics
// (ATE with Umeyama alignment, RPE) as TUM's tools.
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/pose.h"

namespace s2d {

struct DepthMetrics {
  double rmse = 0;    // m
  double mae = 0;     // m
  double rel = 0;     // mean |pred - gt| / gt
  double lg10 = 0;    // mean |log10 pred - log10 gt|
  double irmse = 0;   // 1/m
  double imae = 0;    // 1/m
  double delta1 = 0;  // fraction with max(pred/gt, gt/pred) < 1.25
  double delta2 = 0;  // < 1.25^2
  double delta3 = 0;  // < 1.25^3
  size_t valid_pixels = 0;
};

// Metrics of one image over pixels with gt > 0 (and mask != 0 when a CV_8U mask
// is given). Predictions are clamped to >= kMinDepthForMetrics before log and inverse.
constexpr double kMinDepthForMetrics = 1e-3;  // m
DepthMetrics ComputeDepthMetrics(const cv::Mat& pred_m, const cv::Mat& gt_m,
                                 const cv::Mat& mask = cv::Mat());

// Mean of per-image metrics (the paper's protocol). Images without valid pixels are skipped.
class DepthMetricsAverage {
 public:
  void Add(const DepthMetrics& m);
  DepthMetrics Mean() const;
  size_t count() const { return count_; }

 private:
  DepthMetrics sum_;
  size_t count_ = 0;
};

// Pairs (gt index, est index) matched by nearest timestamp within max_dt seconds,
// each pose used at most once (TUM associate.py).
std::vector<std::pair<size_t, size_t>> AssociateByTimestamp(const Trajectory& gt,
                                                            const Trajectory& est,
                                                            double max_dt = 0.02);

// Similarity transform s * R * x + t minimising sum |dst - (s R src + t)|^2
// (Umeyama 1991). With with_scale = false, s = 1 (SE(3)).
struct Similarity3 {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const {
    return scale * rotation * x + translation;
  }
};
Similarity3 AlignUmeyama(const std::vector<Eigen::Vector3d>& src,
                         const std::vector<Eigen::Vector3d>& dst, bool with_scale);

struct TrajectoryErrors {
  size_t matched_poses = 0;
  double ate_sim3_rmse = 0;  // m, after Sim(3) alignment
  double ate_se3_rmse = 0;   // m, after SE(3) alignment
  double sim3_scale = 1;     // scale of the Sim(3) alignment (est -> gt)
  double rpe_trans_rmse = 0; // m, relative translation error over rpe_delta frames (Sim(3)-scaled est)
  double rpe_rot_rmse_deg = 0;
  int rpe_delta = 1;
  double gt_path_length = 0; // m
  // Scale drift: a Sim(3) fitted to each window of scale_window ground-truth
  // frames (windows with fewer than 10 matched poses or under 5 cm of path are
  // skipped); drift = (max - min) / median of those scales, 0 with one window.
  int scale_window = 100;
  std::vector<double> window_scales;
  double scale_drift = 0;
  // Rotation gain: per camera axis, the least-squares slope of the estimate's
  // relative rotation vectors over rotation_delta matched poses on the
  // ground truth's; rotation_gain_all is one slope over the three axes.
  // 1 = right; below 1 the estimate turns too little, as a focal length that
  // is too long makes it do about x and y (the roll, z, does not depend on
  // it). 0 = no pairs, or an axis the camera hardly turns about.
  int rotation_delta = 15;
  Eigen::Vector3d rotation_gain = Eigen::Vector3d::Zero();
  double rotation_gain_all = 0;
};
TrajectoryErrors EvaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                    int rpe_delta = 1, double max_dt = 0.02,
                                    int scale_window = 100);

}  // namespace s2d
