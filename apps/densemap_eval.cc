// The densemap pipeline's evaluation modes: sparse depth from ground truth,
// the ideal densifier, densify error and the map's alignment to ground truth.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <Eigen/SVD>

#include "densemap_internal.h"
#include "s2d/core/error.h"
#include "s2d/densify/sparse_depth.h"

namespace s2d::app::internal {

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

cv::Mat EvaluationSparseDepth(const Job& job, const PinholeCamera& camera,
                              const DensemapConfig& config, size_t* far, double* vo_per_gt) {
  const Keyframe& kf = job.keyframe;
  const PoseSource poses = config.poses();
  const LandmarkDepth landmarks = config.landmarks();
  std::vector<Eigen::Vector3d> points;
  points.reserve(kf.landmarks.size());
  for (const auto& obs : kf.landmarks) points.push_back(obs.point_in_world);
  cv::Mat sparse = SparseDepthFromPoints(points, kf.world_from_cam, camera);
  *far += DropFarSamples(sparse, config.mapping.max_depth_m);
  *vo_per_gt = 0;
  if (CountSamples(sparse) < config.min_sparse_samples) return cv::Mat();
  if (poses == PoseSource::kGt && !job.gt_pose)
    throw Error("frame " + std::to_string(kf.frame_index) + " has no ground-truth pose (pose_source gt)");
  // VO map units per metre, measured at the landmarks.
  *vo_per_gt = job.gt_depth.empty() ? 0.0 : MedianRatio(sparse, job.gt_depth);
  if (landmarks == LandmarkDepth::kVo && *vo_per_gt > 0) {
    // Metric poses need metric samples: the keyframe's median GT / VO ratio
    // takes out the VO's scale (and its drift, an error of the trajectory),
    // and what stays is each landmark's depth error beyond it.
    sparse *= 1.0 / *vo_per_gt;
  } else if (landmarks == LandmarkDepth::kGt) {
    if (job.gt_depth.empty())
      throw Error("frame " + std::to_string(kf.frame_index) +
                  " has no ground-truth depth (landmark_depth gt)");
    // Same pixels, true depth. With VO poses the map is in the VO's units, so
    // the true depth is brought into them with this keyframe's median ratio
    // (a per-keyframe scale, not per landmark: what remains is the error a
    // landmark has beyond the keyframe's scale).
    const float scale = poses == PoseSource::kVo ? static_cast<float>(*vo_per_gt) : 1.f;
    const float max_depth = static_cast<float>(config.mapping.max_depth_m);
    for (int r = 0; r < sparse.rows; ++r) {
      float* z = sparse.ptr<float>(r);
      const float* g = job.gt_depth.ptr<float>(r);
      for (int c = 0; c < sparse.cols; ++c)
        if (z[c] > 0) z[c] = g[c] > 0 && g[c] * scale <= max_depth ? g[c] * scale : 0.f;
    }
    if (config.landmark_noise > 0 || config.landmark_outliers > 0)
      PerturbSamples(config.landmark_noise, config.landmark_outliers,
                     static_cast<uint32_t>(kf.frame_index), &sparse);
  }
  return sparse;
}

void PerturbSamples(double noise, double outliers, uint32_t seed, cv::Mat* sparse) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0, noise > 0 ? noise : 1);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (int r = 0; r < sparse->rows; ++r) {
    float* z = sparse->ptr<float>(r);
    for (int c = 0; c < sparse->cols; ++c) {
      if (!(z[c] > 0)) continue;
      double factor = noise > 0 ? std::max(0.5, 1 + gauss(rng)) : 1.0;
      if (uniform(rng) < outliers) {
        const double off = 0.1 + 0.3 * uniform(rng);
        factor *= uniform(rng) < 0.5 ? 1 - off : 1 + off;
      }
      z[c] = static_cast<float>(z[c] * factor);
    }
  }
}

DensePrediction IdealPrediction(const cv::Mat& gt, const cv::Mat& sparse, PoseSource poses,
                                const DepthPredictorOptions& o) {
  DensePrediction p;
  p.depth = poses == PoseSource::kGt ? gt : gt * MedianRatio(sparse, gt);
  p.trusted = TrustedRegion(sparse, o.max_distance_to_sample_px);
  p.confidence = DepthConfidence(sparse, o.confidence_distance_px, o.confidence_spread,
                                 o.confidence_window_px);
  p.confidence.setTo(0, p.trusted == 0);
  if (o.min_confidence > 0) p.trusted.setTo(0, p.confidence < o.min_confidence);
  return p;
}

void AddDensifyError(const DensifiedKeyframe& d, const cv::Mat& gt, double* sum, size_t* count) {
  for (int r = 0; r < d.depth.rows; r += 2) {
    for (int c = 0; c < d.depth.cols; c += 2) {
      const float g = gt.at<float>(r, c);
      if (g > 0 && d.trusted.at<uint8_t>(r, c)) {
        *sum += std::abs(d.depth.at<float>(r, c) - g);
        ++*count;
      }
    }
  }
}

}  // namespace s2d::app::internal
