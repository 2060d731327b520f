#include "geometry.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <limits>
#include <memory>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/absolute_pose/AbsolutePoseSacProblem.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>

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
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    // Points behind the camera get a large but finite residual (never NaN).
    T z = p[2];
    if (z < T(1e-6)) z = T(1e-6);
    residual[0] = T(fx_) * (p[0] / z - T(n_.x()));
    residual[1] = T(fy_) * (p[1] / z - T(n_.y()));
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

struct FixedPointCost {
  FixedPointCost(const Eigen::Vector3d& x, const Eigen::Vector2d& n, double fx, double fy,
                 double weight)
      : cost_(n, fx, fy, weight), x_(x) {}
  template <class T>
  bool operator()(const T* pose, T* residual) const {
    const T point[3] = {T(x_.x()), T(x_.y()), T(x_.z())};
    return cost_(pose, point, residual);
  }
  ReprojectionCost cost_;
  Eigen::Vector3d x_;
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
  ransac.sac_model_ = std::make_shared<Problem>(adapter, Problem::STEWENIUS, /*randomSeed=*/false);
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
                                        const RansacOptions& options) {
  AbsolutePoseResult result;
  const size_t n = bearings.size();
  result.inliers.assign(n, 0);
  if (n < 4 || points_in_world.size() != n) return result;
  opengv::bearingVectors_t b(bearings.begin(), bearings.end());
  opengv::points_t p(points_in_world.begin(), points_in_world.end());
  opengv::absolute_pose::CentralAbsoluteAdapter adapter(b, p);
  using Problem = opengv::sac_problems::absolute_pose::AbsolutePoseSacProblem;
  opengv::sac::Ransac<Problem> ransac;
  ransac.sac_model_ = std::make_shared<Problem>(adapter, Problem::KNEIP, /*randomSeed=*/false);
  ransac.threshold_ = options.OpenGvThreshold();
  ransac.max_iterations_ = options.max_iterations;
  ransac.probability_ = options.probability;
  if (!ransac.computeModel() || ransac.inliers_.size() < 4) return result;
  // OpenGV's absolute methods return world_from_cam.
  const Eigen::Isometry3d world_from_cam = FromOpenGv(ransac.model_coefficients_);
  if (!IsFinite(world_from_cam)) return result;
  result.cam_from_world = world_from_cam.inverse();
  for (int i : ransac.inliers_) result.inliers[i] = 1;
  result.num_inliers = static_cast<int>(ransac.inliers_.size());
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

void RefinePose(const std::vector<Eigen::Vector3d>& points_in_world,
                const std::vector<Eigen::Vector2d>& normalized, double fx, double fy,
                double huber_px, int max_iterations, Eigen::Isometry3d* cam_from_world,
                const std::vector<double>& weights) {
  if (points_in_world.size() < 4 || points_in_world.size() != normalized.size()) return;
  double params[6];
  ToParams(*cam_from_world, params);
  // One loss for all residuals: a small problem solved every frame, allocations matter.
  ceres::HuberLoss loss(huber_px);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (size_t i = 0; i < points_in_world.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<FixedPointCost, 2, 6>(new FixedPointCost(
        points_in_world[i], normalized[i], fx, fy, weights.empty() ? 1.0 : weights[i]));
    problem.AddResidualBlock(cost, &loss, params);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const Eigen::Isometry3d refined = FromParams(params);
  if (summary.IsSolutionUsable() && IsFinite(refined)) *cam_from_world = refined;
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
  for (const BaObservation& o : ba->observations) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 3>(
        new ReprojectionCost(o.normalized, fx, fy, o.weight));
    problem.AddResidualBlock(cost, new ceres::HuberLoss(huber_px), &cams[6 * o.camera],
                             &points[3 * o.point]);
  }
  if (problem.NumResidualBlocks() == 0) return out;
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
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.usable = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
  if (!out.usable) return out;
  for (size_t i = 0; i < num_cameras; ++i) {
    const Eigen::Isometry3d pose = FromParams(&cams[6 * i]);
    if (IsFinite(pose)) ba->cam_from_world[i] = pose;
  }
  for (size_t i = 0; i < ba->points_in_world.size(); ++i) {
    const Eigen::Vector3d p(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
    if (p.allFinite()) ba->points_in_world[i] = p;
  }
  return out;
}

}  // namespace s2d::vo
