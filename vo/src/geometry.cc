#include "geometry.h"

#include "ceres_solve.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <ceres/tiny_solver.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>
#include <random>

namespace s2d::vo {
namespace {

// OpenGV's [R t] (3x4) -> isometry (the same frames: a_from_b).
Eigen::Isometry3d FromOpenGv(const opengv::transformation_t& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = t.block<3, 3>(0, 0);
  pose.translation() = t.col(3);
  return pose;
}

bool IsFinite(const Eigen::Isometry3d& pose) { return pose.matrix().allFinite(); }

// Camera pose as 6 doubles: angle-axis of cam_from_world's rotation, then translation.
void ToParams(const Eigen::Isometry3d& cam_from_world, double* params) {
  const Eigen::AngleAxisd aa(cam_from_world.rotation());
  const Eigen::Vector3d v = aa.angle() * aa.axis();
  for (int i = 0; i < 3; ++i) {
    params[i] = v[i];
    params[3 + i] = cam_from_world.translation()[i];
  }
}

Eigen::Isometry3d FromParams(const double* params) {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(params, ceres::ColumnMajorAdapter3x3(r.data()));
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = r;
  pose.translation() = Eigen::Vector3d(params[3], params[4], params[5]);
  return pose;
}

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& n, double fx, double fy, double weight = 1)
      : n_(n), fx_(weight * fx), fy_(weight * fy) {}
  template <class T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    const T unit_scale(1);
    return (*this)(pose, point, &unit_scale, residual);
  }
  // focal_scale: the camera's focal lengths are fx, fy times it. The
  // observation n was normalised with fx, fy, so the pixel residual is
  // fx * (scale * x / z - n.x).
  template <class T>
  bool operator()(const T* pose, const T* point, const T* focal_scale, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    // Points behind the camera get a large but finite residual (never NaN).
    T z = p[2];
    if (z < T(1e-6)) z = T(1e-6);
    residual[0] = T(fx_) * (focal_scale[0] * p[0] / z - T(n_.x()));
    residual[1] = T(fy_) * (focal_scale[0] * p[1] / z - T(n_.y()));
    return true;
  }
  Eigen::Vector2d n_;
  double fx_, fy_;
};

// (z - d) / (sigma d), scaled so that one sigma weighs like huber_px pixels.
struct DepthPriorCost {
  DepthPriorCost(double depth_m, double sigma, double weight)
      : depth_(depth_m), inv_sigma_(weight / (sigma * depth_m)) {}
  template <class T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    residual[0] = (p[2] + pose[5] - T(depth_)) * T(inv_sigma_);
    return true;
  }
  double depth_, inv_sigma_;
};

}  // namespace

double RansacOptions::OpenGvThreshold() const {
  return 1.0 - std::cos(std::atan(threshold_px / focal_px));
}

RelativePoseResult EstimateRelativePose(const std::vector<Eigen::Vector3d>& bearings1,
                                        const std::vector<Eigen::Vector3d>& bearings2,
                                        const RansacOptions& options) {
  RelativePoseResult result;
  const size_t n = bearings1.size();
  result.inliers.assign(n, 0);
  if (n < 8 || bearings2.size() != n) return result;
  opengv::bearingVectors_t b1(bearings1.begin(), bearings1.end());
  opengv::bearingVectors_t b2(bearings2.begin(), bearings2.end());
  opengv::relative_pose::CentralRelativeAdapter adapter(b1, b2);
  using Problem = opengv::sac_problems::relative_pose::CentralRelativePoseSacProblem;
  opengv::sac::Ransac<Problem> ransac;
  auto problem = std::make_shared<Problem>(adapter, Problem::STEWENIUS, /*randomSeed=*/false);
  // OpenGV binds its generator at construction: reseed both.
  problem->rng_alg_.seed(options.seed);
  problem->rng_gen_ = std::make_shared<std::function<int()>>(
      std::bind(*problem->rng_dist_, problem->rng_alg_));
  ransac.sac_model_ = problem;
  ransac.threshold_ = options.OpenGvThreshold();
  ransac.max_iterations_ = options.max_iterations;
  ransac.probability_ = options.probability;
  if (!ransac.computeModel() || ransac.inliers_.size() < 8) return result;
  // OpenGV returns cam1_from_cam2; polish it on the inliers, then convert once here.
  opengv::transformation_t model = ransac.model_coefficients_;
  adapter.setR12(model.block<3, 3>(0, 0));
  adapter.sett12(model.col(3));
  const opengv::transformation_t refined =
      opengv::relative_pose::optimize_nonlinear(adapter, ransac.inliers_);
  if (refined.allFinite()) model = refined;
  Eigen::Isometry3d cam1_from_cam2 = FromOpenGv(model);
  const double norm = cam1_from_cam2.translation().norm();
  if (!IsFinite(cam1_from_cam2) || norm < 1e-12) return result;
  cam1_from_cam2.translation() /= norm;
  result.cam2_from_cam1 = cam1_from_cam2.inverse();
  // Inliers of the polished model.
  std::vector<int> indices(n);
  for (size_t i = 0; i < n; ++i) indices[i] = static_cast<int>(i);
  std::vector<double> distances;
  Problem check(adapter, Problem::STEWENIUS, false);
  model.col(3) /= norm;
  check.getSelectedDistancesToModel(model, indices, distances);
  for (size_t i = 0; i < n; ++i) {
    if (distances[i] < ransac.threshold_) {
      result.inliers[i] = 1;
      ++result.num_inliers;
    }
  }
  result.success = result.num_inliers >= 8;
  return result;
}

AbsolutePoseResult EstimateAbsolutePose(const std::vector<Eigen::Vector3d>& bearings,
                                        const std::vector<Eigen::Vector3d>& points_in_world,
                                        const RansacOptions& options,
                                        const std::vector<double>& sigma) {
  AbsolutePoseResult result;
  const size_t n = bearings.size();
  result.inliers.assign(n, 0);
  if (n < 4 || points_in_world.size() != n || (!sigma.empty() && sigma.size() != n)) return result;
  opengv::bearingVectors_t b(bearings.begin(), bearings.end());
  opengv::points_t p(points_in_world.begin(), points_in_world.end());
  const opengv::absolute_pose::CentralAbsoluteAdapter adapter(b, p);
  // 1 - cos grows with the square of the angle, so with the square of sigma.
  std::vector<double> threshold(n, options.OpenGvThreshold());
  for (size_t i = 0; i < sigma.size(); ++i) threshold[i] *= sigma[i] * sigma[i];
  // 1 - cos(angle) between the bearing and the ray to the point.
  const auto error = [&](const Eigen::Isometry3d& cam_from_world, size_t i) {
    const Eigen::Vector3d ray = cam_from_world * points_in_world[i];
    const double norm = ray.norm();
    return norm > 0 ? 1.0 - bearings[i].dot(ray) / norm : 2.0;
  };
  const auto count = [&](const Eigen::Isometry3d& cam_from_world) {
    int c = 0;
    for (size_t i = 0; i < n; ++i) c += error(cam_from_world, i) < threshold[i];
    return c;
  };
  Eigen::Isometry3d best = Eigen::Isometry3d::Identity();
  int best_count = 0;
  const double log_failure = std::log(1.0 - options.probability);
  double needed = options.max_iterations;  // samples for the confidence, from the best ratio
  const auto update_needed = [&] {
    const double w4 = std::pow(static_cast<double>(best_count) / n, 4);
    const double all_good = std::clamp(w4, 1e-12, 1.0 - 1e-12);
    needed = log_failure / std::log(1.0 - all_good);
  };
  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  for (int it = 0; it < options.max_iterations && it < needed; ++it) {
    size_t s[4];
    for (int k = 0; k < 4; ++k) {
      bool repeated;
      do {
        s[k] = pick(rng);
        repeated = false;
        for (int j = 0; j < k; ++j) repeated |= s[j] == s[k];
      } while (repeated);
    }
    // OpenGV's absolute methods return world_from_cam.
    const opengv::transformations_t solutions =
        opengv::absolute_pose::p3p_kneip(adapter, s[0], s[1], s[2]);
    double best_fourth = std::numeric_limits<double>::infinity();
    Eigen::Isometry3d hypothesis = Eigen::Isometry3d::Identity();
    for (const opengv::transformation_t& t : solutions) {
      const Eigen::Isometry3d world_from_cam = FromOpenGv(t);
      if (!IsFinite(world_from_cam)) continue;
      const Eigen::Isometry3d cam_from_world = world_from_cam.inverse();
      const double e = error(cam_from_world, s[3]);
      if (e < best_fourth) {
        best_fourth = e;
        hypothesis = cam_from_world;
      }
    }
    if (!std::isfinite(best_fourth)) continue;  // degenerate sample
    const int c = count(hypothesis);
    if (c > best_count) {
      best_count = c;
      best = hypothesis;
      update_needed();
    }
  }
  if (best_count < 4) return result;
  for (size_t i = 0; i < n; ++i) result.inliers[i] = error(best, i) < threshold[i];
  result.cam_from_world = best;
  result.num_inliers = best_count;
  result.success = true;
  return result;
}

bool Triangulate(const Eigen::Isometry3d& cam1_from_world, const Eigen::Isometry3d& cam2_from_world,
                 const Eigen::Vector2d& n1, const Eigen::Vector2d& n2,
                 Eigen::Vector3d* point_in_world) {
  const Eigen::Matrix<double, 3, 4> p1 = cam1_from_world.matrix().topRows<3>();
  const Eigen::Matrix<double, 3, 4> p2 = cam2_from_world.matrix().topRows<3>();
  Eigen::Matrix4d a;
  a.row(0) = n1.x() * p1.row(2) - p1.row(0);
  a.row(1) = n1.y() * p1.row(2) - p1.row(1);
  a.row(2) = n2.x() * p2.row(2) - p2.row(0);
  a.row(3) = n2.y() * p2.row(2) - p2.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  if (std::abs(x[3]) < 1e-12) return false;
  *point_in_world = x.head<3>() / x[3];
  return point_in_world->allFinite();
}

double ParallaxAngle(const Eigen::Isometry3d& cam1_from_world,
                     const Eigen::Isometry3d& cam2_from_world,
                     const Eigen::Vector3d& point_in_world) {
  const Eigen::Vector3d c1 = cam1_from_world.inverse().translation();
  const Eigen::Vector3d c2 = cam2_from_world.inverse().translation();
  const Eigen::Vector3d r1 = (point_in_world - c1).normalized();
  const Eigen::Vector3d r2 = (point_in_world - c2).normalized();
  return std::acos(std::clamp(r1.dot(r2), -1.0, 1.0));
}

double ReprojectionErrorSq(const Eigen::Isometry3d& cam_from_world,
                           const Eigen::Vector3d& point_in_world, const Eigen::Vector2d& normalized,
                           double fx, double fy) {
  const Eigen::Vector3d p = cam_from_world * point_in_world;
  if (!(p.z() > 1e-6)) return std::numeric_limits<double>::infinity();
  const double dx = fx * (p.x() / p.z() - normalized.x());
  const double dy = fy * (p.y() / p.z() - normalized.y());
  return dx * dx + dy * dy;
}

namespace {

// exp(w) applied on the left of pose, then translated by v (d = [w v]).
Eigen::Isometry3d ExpLeft(const double* d, const Eigen::Isometry3d& pose) {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(d, ceres::ColumnMajorAdapter3x3(r.data()));
  Eigen::Isometry3d inc = Eigen::Isometry3d::Identity();
  inc.linear() = r;
  inc.translation() = Eigen::Vector3d(d[3], d[4], d[5]);
  return inc * pose;
}

// The motion-only refinement for ceres::TinySolver: parameters d = [w v], the
// increment ExpLeft(d, start); residuals the weighted pixel errors, each
// point's 2-vector r scaled by sqrt(rho(s) / s), s = |r|^2, so that
// 0.5 |residuals|^2 is the Huber cost 0.5 sum rho(s) (Ceres' convention).
// The Jacobian is analytic and exact, the scale factor included.
struct PoseCost {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 6 };

  const std::vector<Eigen::Vector3d>& points;
  const std::vector<Eigen::Vector2d>& normalized;
  const std::vector<double>& weights;
  double fx, fy, huber;
  Eigen::Isometry3d start;
  const CentrePrior* prior;  // null: none

  int NumObservationResiduals() const { return 2 * static_cast<int>(points.size()); }
  int NumResiduals() const { return NumObservationResiduals() + (prior ? 3 : 0); }

  bool operator()(const double* d, double* residuals, double* jacobian) const {
    const Eigen::Isometry3d pose = ExpLeft(d, start);
    const Eigen::Vector3d v(d[3], d[4], d[5]);
    // Left Jacobian of SO(3): exp(w + dw) = exp(J dw) exp(w) to first order.
    const Eigen::Vector3d w(d[0], d[1], d[2]);
    const double angle = w.norm();
    Eigen::Matrix3d wx;
    wx << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    const double a = angle < 1e-4 ? 0.5 : (1 - std::cos(angle)) / (angle * angle);
    const double b = angle < 1e-4 ? 1.0 / 6 : (angle - std::sin(angle)) / (angle * angle * angle);
    const Eigen::Matrix3d left_jacobian = Eigen::Matrix3d::Identity() + a * wx + b * wx * wx;
    const double h2 = huber * huber;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d p = pose * points[i];
      const bool clamped = p.z() < 1e-6;  // behind the camera: large, finite
      const double z = clamped ? 1e-6 : p.z();
      const double wi = weights.empty() ? 1.0 : weights[i];
      const double ax = wi * fx, ay = wi * fy;
      const Eigen::Vector2d r(ax * (p.x() / z - normalized[i].x()),
                              ay * (p.y() / z - normalized[i].y()));
      const double s = r.squaredNorm();
      // Huber: rho = s inside, 2 h |r| - h^2 outside.
      const double scale = s <= h2 ? 1.0 : std::sqrt((2 * huber * std::sqrt(s) - h2) / s);
      residuals[2 * i] = scale * r.x();
      residuals[2 * i + 1] = scale * r.y();
      if (jacobian == nullptr) continue;
      // d(residual)/d(r): scale I + 2 scale'(s) r r^T.
      Eigen::Matrix2d df_dr = scale * Eigen::Matrix2d::Identity();
      if (s > h2) df_dr -= huber * (std::sqrt(s) - huber) / (s * s * scale) * r * r.transpose();
      Eigen::Matrix<double, 2, 3> dr_dp;
      dr_dp << ax / z, 0, clamped ? 0 : -ax * p.x() / (z * z), 0, ay / z,
          clamped ? 0 : -ay * p.y() / (z * z);
      // d(point in camera)/d[w v] = [-[p - v]x J, I].
      const Eigen::Vector3d q = p - v;
      Eigen::Matrix<double, 3, 6> dp_dd;
      dp_dd.leftCols<3>() << 0, q.z(), -q.y(), -q.z(), 0, q.x(), q.y(), -q.x(), 0;
      dp_dd.leftCols<3>() = dp_dd.leftCols<3>() * left_jacobian;
      dp_dd.rightCols<3>().setIdentity();
      const Eigen::Matrix<double, 2, 6> j = df_dr * dr_dp * dp_dd;
      // TinySolver's Jacobian is column-major, NumResiduals() x 6.
      for (int c = 0; c < 6; ++c) {
        jacobian[c * NumResiduals() + 2 * i] = j(0, c);
        jacobian[c * NumResiduals() + 2 * i + 1] = j(1, c);
      }
    }
    if (prior) {
      // Centre c = -R^T t with R = exp(w) R0, t = exp(w) t0 + v:
      // dc/dv = -R^T, dc/dw = -R^T [v]x J (J the left Jacobian).
      const Eigen::Matrix3d rt = pose.rotation().transpose();
      const Eigen::Vector3d c = -rt * pose.translation();
      const Eigen::Vector3d r = (c - prior->centre_in_world) / prior->sigma;
      const int base = NumObservationResiduals();
      for (int k = 0; k < 3; ++k) residuals[base + k] = r[k];
      if (jacobian != nullptr) {
        Eigen::Matrix3d vx;
        vx << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
        Eigen::Matrix<double, 3, 6> j;
        j.leftCols<3>() = -rt * vx * left_jacobian / prior->sigma;
        j.rightCols<3>() = -rt / prior->sigma;
        for (int c = 0; c < 6; ++c)
          for (int k = 0; k < 3; ++k) jacobian[c * NumResiduals() + base + k] = j(k, c);
      }
    }
    return true;
  }
};

}  // namespace

void RefinePose(const std::vector<Eigen::Vector3d>& points_in_world,
                const std::vector<Eigen::Vector2d>& normalized, double fx, double fy,
                double huber_px, int max_iterations, Eigen::Isometry3d* cam_from_world,
                const std::vector<double>& weights, const CentrePrior* prior) {
  if (points_in_world.size() < 4 || points_in_world.size() != normalized.size()) return;
  if (!weights.empty() && weights.size() != points_in_world.size()) return;
  if (prior && !(prior->sigma > 0 && prior->centre_in_world.allFinite())) prior = nullptr;
  // Ceres' small dense solver: no ceres::Problem to build on every frame.
  const PoseCost cost{points_in_world, normalized, weights, fx, fy, huber_px, *cam_from_world,
                      prior};
  Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::VectorXd residuals(cost.NumResiduals());
  cost(d.data(), residuals.data(), nullptr);
  const double initial_cost = 0.5 * residuals.squaredNorm();
  if (!std::isfinite(initial_cost)) return;
  ceres::TinySolver<PoseCost> solver;
  // TinySolver counts the first evaluation as an iteration.
  solver.options.max_num_iterations = max_iterations + 1;
  // Ceres' relative function tolerance; TinySolver's is absolute, on 2 * cost.
  solver.options.function_tolerance = 2e-6 * initial_cost;
  solver.Solve(cost, &d);
  Eigen::Isometry3d pose = ExpLeft(d.data(), *cam_from_world);
  // Keep the rotation orthonormal over many frames of refinement.
  pose.linear() = Eigen::Quaterniond(pose.rotation()).normalized().toRotationMatrix();
  if (IsFinite(pose)) *cam_from_world = pose;
}

BaSummary BundleAdjust(double fx, double fy, double huber_px, int max_iterations, BaProblem* ba) {
  BaSummary out;
  const size_t num_cameras = ba->cam_from_world.size();
  std::vector<double> cams(6 * num_cameras);
  for (size_t i = 0; i < num_cameras; ++i) ToParams(ba->cam_from_world[i], &cams[6 * i]);
  std::vector<double> points(3 * ba->points_in_world.size());
  for (size_t i = 0; i < ba->points_in_world.size(); ++i) {
    for (int k = 0; k < 3; ++k) points[3 * i + k] = ba->points_in_world[i][k];
  }
  ceres::Problem problem;
  double focal_scale = ba->focal_scale.value_or(1);
  for (const BaObservation& o : ba->observations) {
    auto* reprojection = new ReprojectionCost(o.normalized, fx, fy, o.weight);
    if (ba->focal_scale) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 3, 1>(reprojection),
          new ceres::HuberLoss(huber_px), &cams[6 * o.camera], &points[3 * o.point], &focal_scale);
    } else {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 3>(reprojection),
          new ceres::HuberLoss(huber_px), &cams[6 * o.camera], &points[3 * o.point]);
    }
  }
  if (problem.NumResidualBlocks() == 0) return out;
  if (ba->focal_scale) problem.SetParameterLowerBound(&focal_scale, 0, 0.2);
  for (const BaDepthPrior& d : ba->depth_priors) {
    if (!(d.depth_m > 0) || ba->depth_prior_sigma <= 0) continue;
    auto* cost = new ceres::AutoDiffCostFunction<DepthPriorCost, 1, 6, 3>(
        new DepthPriorCost(d.depth_m, ba->depth_prior_sigma, huber_px));
    problem.AddResidualBlock(cost, new ceres::HuberLoss(huber_px), &cams[6 * d.camera],
                             &points[3 * d.point]);
  }
  for (size_t i = 0; i < num_cameras; ++i) {
    if (ba->camera_fixed[i] && problem.HasParameterBlock(&cams[6 * i])) {
      problem.SetParameterBlockConstant(&cams[6 * i]);
    }
  }
  SolveQuietly(ceres::DENSE_SCHUR, max_iterations, &problem, &out);
  if (!out.usable) return out;
  for (size_t i = 0; i < num_cameras; ++i) {
    const Eigen::Isometry3d pose = FromParams(&cams[6 * i]);
    if (IsFinite(pose)) ba->cam_from_world[i] = pose;
  }
  if (ba->focal_scale && std::isfinite(focal_scale)) ba->focal_scale = focal_scale;
  for (size_t i = 0; i < ba->points_in_world.size(); ++i) {
    const Eigen::Vector3d p(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
    if (p.allFinite()) ba->points_in_world[i] = p;
  }
  return out;
}

Eigen::Isometry3d SplitMotion(const Eigen::Isometry3d& motion, int n) {
  const Eigen::AngleAxisd aa(motion.rotation());
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  step.linear() = Eigen::AngleAxisd(aa.angle() / n, aa.axis()).toRotationMatrix();
  step.translation() = motion.translation() / n;
  return step;
}

Eigen::Isometry3d RepeatMotion(const Eigen::Isometry3d& step, int n) {
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
  for (int i = 0; i < n; ++i) motion = step * motion;
  return motion;
}

}  // namespace s2d::vo
