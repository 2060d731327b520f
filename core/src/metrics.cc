#include "s2d/core/metrics.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "s2d/core/error.h"

namespace s2d {

DepthMetrics ComputeDepthMetrics(const cv::Mat& pred_m, const cv::Mat& gt_m, const cv::Mat& mask) {
  Require(pred_m.type() == CV_32F && gt_m.type() == CV_32F,
          "ComputeDepthMetrics: prediction and ground truth must be CV_32F");
  Require(pred_m.size() == gt_m.size(),
          "ComputeDepthMetrics: prediction is " + std::to_string(pred_m.cols) + "x" +
              std::to_string(pred_m.rows) + ", ground truth " + std::to_string(gt_m.cols) + "x" +
              std::to_string(gt_m.rows));
  Require(mask.empty() || (mask.type() == CV_8U && mask.size() == gt_m.size()),
          "ComputeDepthMetrics: mask must be CV_8U of the ground truth's size");
  // Sums in double; a 640x480 image has 3e5 terms.
  double se = 0, ae = 0, rel = 0, lg = 0, ise = 0, iae = 0;
  size_t d1 = 0, d2 = 0, d3 = 0, n = 0;
  const double t1 = 1.25, t2 = 1.25 * 1.25, t3 = 1.25 * 1.25 * 1.25;
  for (int r = 0; r < gt_m.rows; ++r) {
    const float* g = gt_m.ptr<float>(r);
    const float* p = pred_m.ptr<float>(r);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(r);
    for (int c = 0; c < gt_m.cols; ++c) {
      if (!(g[c] > 0) || !std::isfinite(g[c])) continue;
      if (m && m[c] == 0) continue;
      const double gt = g[c];
      // A non-finite prediction counts as the smallest admissible depth: it is
      // an error of the predictor and must not vanish from the average.
      const double pred = std::isfinite(p[c]) ? p[c] : kMinDepthForMetrics;
      const double pc = std::max(pred, kMinDepthForMetrics);
      const double e = pred - gt;
      se += e * e;
      ae += std::abs(e);
      rel += std::abs(e) / gt;
      lg += std::abs(std::log10(pc) - std::log10(gt));
      const double ie = 1.0 / pc - 1.0 / gt;
      ise += ie * ie;
      iae += std::abs(ie);
      const double ratio = std::max(pc / gt, gt / pc);
      d1 += ratio < t1;
      d2 += ratio < t2;
      d3 += ratio < t3;
      ++n;
    }
  }
  DepthMetrics out;
  out.valid_pixels = n;
  if (n == 0) return out;
  const double inv_n = 1.0 / static_cast<double>(n);
  out.rmse = std::sqrt(se * inv_n);
  out.mae = ae * inv_n;
  out.rel = rel * inv_n;
  out.lg10 = lg * inv_n;
  out.irmse = std::sqrt(ise * inv_n);
  out.imae = iae * inv_n;
  out.delta1 = d1 * inv_n;
  out.delta2 = d2 * inv_n;
  out.delta3 = d3 * inv_n;
  return out;
}

void DepthMetricsAverage::Add(const DepthMetrics& m) {
  if (m.valid_pixels == 0) return;
  sum_.rmse += m.rmse;
  sum_.mae += m.mae;
  sum_.rel += m.rel;
  sum_.lg10 += m.lg10;
  sum_.irmse += m.irmse;
  sum_.imae += m.imae;
  sum_.delta1 += m.delta1;
  sum_.delta2 += m.delta2;
  sum_.delta3 += m.delta3;
  sum_.valid_pixels += m.valid_pixels;
  ++count_;
}

DepthMetrics DepthMetricsAverage::Mean() const {
  DepthMetrics out;
  if (count_ == 0) return out;
  const double k = 1.0 / static_cast<double>(count_);
  out.rmse = sum_.rmse * k;
  out.mae = sum_.mae * k;
  out.rel = sum_.rel * k;
  out.lg10 = sum_.lg10 * k;
  out.irmse = sum_.irmse * k;
  out.imae = sum_.imae * k;
  out.delta1 = sum_.delta1 * k;
  out.delta2 = sum_.delta2 * k;
  out.delta3 = sum_.delta3 * k;
  out.valid_pixels = sum_.valid_pixels;  // total over all images
  return out;
}

std::vector<std::pair<size_t, size_t>> AssociateByTimestamp(const Trajectory& gt,
                                                            const Trajectory& est, double max_dt) {
  // As TUM's associate.py: every candidate pair within max_dt, taken greedily by
  // increasing time difference, each pose used at most once.
  std::vector<size_t> est_order(est.size());
  std::iota(est_order.begin(), est_order.end(), 0);
  std::sort(est_order.begin(), est_order.end(),
            [&](size_t a, size_t b) { return est[a].timestamp < est[b].timestamp; });
  struct Candidate {
    double dt;
    size_t gt, est;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < gt.size(); ++i) {
    const double t = gt[i].timestamp;
    auto it = std::lower_bound(est_order.begin(), est_order.end(), t - max_dt,
                               [&](size_t j, double v) { return est[j].timestamp < v; });
    for (; it != est_order.end() && est[*it].timestamp <= t + max_dt; ++it) {
      candidates.push_back({std::abs(est[*it].timestamp - t), i, *it});
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.dt < b.dt; });
  std::vector<bool> gt_used(gt.size(), false), est_used(est.size(), false);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const Candidate& c : candidates) {
    if (gt_used[c.gt] || est_used[c.est]) continue;
    gt_used[c.gt] = est_used[c.est] = true;
    matches.emplace_back(c.gt, c.est);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

Similarity3 AlignUmeyama(const std::vector<Eigen::Vector3d>& src,
                         const std::vector<Eigen::Vector3d>& dst, bool with_scale) {
  Require(src.size() == dst.size(), "AlignUmeyama: " + std::to_string(src.size()) +
                                        " source points but " + std::to_string(dst.size()) +
                                        " destination points");
  Require(src.size() >= 3,
          "AlignUmeyama: need at least 3 point pairs, got " + std::to_string(src.size()));
  const double n = static_cast<double>(src.size());
  Eigen::Vector3d mean_src = Eigen::Vector3d::Zero(), mean_dst = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    mean_src += src[i];
    mean_dst += dst[i];
  }
  mean_src /= n;
  mean_dst /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var_src = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    const Eigen::Vector3d s = src[i] - mean_src;
    cov += (dst[i] - mean_dst) * s.transpose();
    var_src += s.squaredNorm();
  }
  cov /= n;
  var_src /= n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign(1, 1, 1);
  // Reflection guard (Umeyama eq. 39): force det(R) = +1.
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign(2) = -1;
  Similarity3 out;
  out.rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  out.scale = 1;
  if (with_scale) {
    Require(var_src > 1e-18, "AlignUmeyama: source points are all identical, scale undefined");
    out.scale = svd.singularValues().dot(sign) / var_src;
  }
  out.translation = mean_dst - out.scale * out.rotation * mean_src;
  return out;
}

namespace {

double AlignedRmse(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                   const Similarity3& sim) {
  double se = 0;
  for (size_t i = 0; i < src.size(); ++i) se += (dst[i] - sim(src[i])).squaredNorm();
  return std::sqrt(se / static_cast<double>(src.size()));
}

}  // namespace

TrajectoryErrors EvaluateTrajectory(const Trajectory& gt, const Trajectory& est, int rpe_delta,
                                    double max_dt, int scale_window) {
  Require(rpe_delta >= 1,
          "EvaluateTrajectory: rpe_delta = " + std::to_string(rpe_delta) + ": must be >= 1");
  Require(scale_window >= 2,
          "EvaluateTrajectory: scale_window = " + std::to_string(scale_window) + ": must be >= 2");
  const auto matches = AssociateByTimestamp(gt, est, max_dt);
  if (matches.size() < 3) {
    throw Error("EvaluateTrajectory: only " + std::to_string(matches.size()) +
                " poses matched by timestamp within " + std::to_string(max_dt) +
                " s (ground truth has " + std::to_string(gt.size()) + ", estimate " +
                std::to_string(est.size()) + "); need at least 3");
  }
  std::vector<Eigen::Vector3d> gt_pos, est_pos;
  for (const auto& [i, j] : matches) {
    gt_pos.push_back(gt[i].world_from_cam.translation());
    est_pos.push_back(est[j].world_from_cam.translation());
  }
  TrajectoryErrors out;
  out.matched_poses = matches.size();
  out.rpe_delta = rpe_delta;
  const Similarity3 sim3 = AlignUmeyama(est_pos, gt_pos, true);
  const Similarity3 se3 = AlignUmeyama(est_pos, gt_pos, false);
  out.sim3_scale = sim3.scale;
  out.ate_sim3_rmse = AlignedRmse(est_pos, gt_pos, sim3);
  out.ate_se3_rmse = AlignedRmse(est_pos, gt_pos, se3);
  for (size_t k = 1; k < gt_pos.size(); ++k)
    out.gt_path_length += (gt_pos[k] - gt_pos[k - 1]).norm();

  out.scale_window = scale_window;
  for (size_t begin = 0; begin < matches.size();) {
    const size_t window = matches[begin].first / static_cast<size_t>(scale_window);
    size_t end = begin;
    double path = 0;
    while (end < matches.size() && matches[end].first / static_cast<size_t>(scale_window) == window) {
      if (end > begin) path += (gt_pos[end] - gt_pos[end - 1]).norm();
      ++end;
    }
    if (end - begin >= 10 && path >= 0.05) {
      const std::vector<Eigen::Vector3d> e(est_pos.begin() + begin, est_pos.begin() + end),
          g(gt_pos.begin() + begin, gt_pos.begin() + end);
      out.window_scales.push_back(AlignUmeyama(e, g, true).scale);
    }
    begin = end;
  }
  if (out.window_scales.size() >= 2) {
    std::vector<double> s = out.window_scales;
    std::sort(s.begin(), s.end());
    out.scale_drift = (s.back() - s.front()) / s[s.size() / 2];
  }

  // RPE over pairs (k, k + delta) of matched poses. The estimate's relative
  // translation is scaled by the Sim(3) scale so that monocular estimates compare
  // in metres; the global rotation of the alignment cancels in relative motions.
  double se_t = 0, se_r = 0;
  size_t count = 0;
  const size_t delta = static_cast<size_t>(rpe_delta);
  for (size_t k = 0; k + delta < matches.size(); ++k) {
    const Eigen::Isometry3d& g0 = gt[matches[k].first].world_from_cam;
    const Eigen::Isometry3d& g1 = gt[matches[k + delta].first].world_from_cam;
    const Eigen::Isometry3d& e0 = est[matches[k].second].world_from_cam;
    const Eigen::Isometry3d& e1 = est[matches[k + delta].second].world_from_cam;
    const Eigen::Isometry3d gt_rel = g0.inverse() * g1;
    Eigen::Isometry3d est_rel = e0.inverse() * e1;
    est_rel.translation() *= sim3.scale;
    const Eigen::Isometry3d err = gt_rel.inverse() * est_rel;
    se_t += err.translation().squaredNorm();
    const double cos_angle = std::clamp((err.linear().trace() - 1) / 2, -1.0, 1.0);
    const double angle_deg = std::acos(cos_angle) * 180.0 / M_PI;
    se_r += angle_deg * angle_deg;
    ++count;
  }
  if (count > 0) {
    out.rpe_trans_rmse = std::sqrt(se_t / count);
    out.rpe_rot_rmse_deg = std::sqrt(se_r / count);
  }

  const size_t rotation_delta = static_cast<size_t>(out.rotation_delta);
  Eigen::Vector3d est_dot_gt = Eigen::Vector3d::Zero(), gt_dot_gt = Eigen::Vector3d::Zero();
  size_t pairs = 0;
  for (size_t k = 0; k + rotation_delta < matches.size(); ++k, ++pairs) {
    const auto relative = [&](const Trajectory& t, size_t a, size_t b) {
      const Eigen::AngleAxisd r(t[a].world_from_cam.linear().transpose() *
                                t[b].world_from_cam.linear());
      return Eigen::Vector3d(r.angle() * r.axis());
    };
    const Eigen::Vector3d g = relative(gt, matches[k].first, matches[k + rotation_delta].first);
    const Eigen::Vector3d e = relative(est, matches[k].second, matches[k + rotation_delta].second);
    est_dot_gt += e.cwiseProduct(g);
    gt_dot_gt += g.cwiseProduct(g);
  }
  // An axis the camera hardly turns about (RMS under 0.006 degrees) has no gain to measure.
  const double min_turn = static_cast<double>(pairs) * 1e-4 * 1e-4;
  for (int axis = 0; axis < 3; ++axis)
    if (gt_dot_gt[axis] > min_turn) out.rotation_gain[axis] = est_dot_gt[axis] / gt_dot_gt[axis];
  if (pairs > 0 && gt_dot_gt.sum() > min_turn)
    out.rotation_gain_all = est_dot_gt.sum() / gt_dot_gt.sum();
  return out;
}

}  // namespace s2d
