#pragma once
// Internal geometry of the VO (not installed): OpenGV RANSAC wrappers,
// triangulation and Ceres refinement / bundle adjustment. Only Eigen types
// cross this header, so tests can drive it without OpenGV or Ceres headers.
// Observations are normalised image coordinates (x/z, y/z) of undistorted
// points; residuals are scaled by the focal lengths to be in pixels.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

namespace s2d::vo {

struct RansacOptions {
  double threshold_px = 1.5;  // reprojection threshold, pixels
  double focal_px = 500;      // focal length used to turn pixels into an angle
  int max_iterations = 500;
  double probability = 0.999;
  unsigned seed = 12345;  // of the sampling; OpenGV's own fixed seed by default
  // OpenGV's threshold: 1 - cos(angle) of the bearing error.
  double OpenGvThreshold() const;
};

struct RelativePoseResult {
  bool success = false;
  // Pose of camera 2 relative to camera 1, |translation| = 1.
  Eigen::Isometry3d cam2_from_cam1 = Eigen::Isometry3d::Identity();
  std::vector<char> inliers;  // per correspondence
  int num_inliers = 0;
};
// Five-point (Stewenius) in RANSAC on unit bearing vectors.
RelativePoseResult EstimateRelativePose(const std::vector<Eigen::Vector3d>& bearings1,
                                        const std::vector<Eigen::Vector3d>& bearings2,
                                        const RansacOptions& options);

struct AbsolutePoseResult {
  bool success = false;
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
  std::vector<char> inliers;
  int num_inliers = 0;
};
// P3P (Kneip) in RANSAC: minimal samples of 4 (3 for P3P, the 4th picks among
// its solutions), inliers by OpenGV's bearing threshold, the adaptive stop on
// the best inlier ratio, a fixed seed. OpenGV's P3P, our loop: its Ransac
// spends most of the time in per-point virtual calls and allocations.
// sigma (optional, one per point): the point's localisation noise relative to
// a full-resolution keypoint; its inlier threshold grows with it (a keypoint
// of a coarse pyramid level is worth its level's scale in pixels).
AbsolutePoseResult EstimateAbsolutePose(const std::vector<Eigen::Vector3d>& bearings,
                                        const std::vector<Eigen::Vector3d>& points_in_world,
                                        const RansacOptions& options,
                                        const std::vector<double>& sigma = {});

// Linear (DLT) triangulation of normalised observations n1, n2 of two cameras.
// False when the result is not finite.
bool Triangulate(const Eigen::Isometry3d& cam1_from_world, const Eigen::Isometry3d& cam2_from_world,
                 const Eigen::Vector2d& n1, const Eigen::Vector2d& n2,
                 Eigen::Vector3d* point_in_world);
// Angle between the two viewing rays of a point, radians.
double ParallaxAngle(const Eigen::Isometry3d& cam1_from_world,
                     const Eigen::Isometry3d& cam2_from_world,
                     const Eigen::Vector3d& point_in_world);
// Squared reprojection error in pixels (infinity for points behind the camera).
// One of n equal steps of `motion` (rotation angle and translation divided by
// n), and `step` applied n times: the constant-velocity model over n frame intervals.
Eigen::Isometry3d SplitMotion(const Eigen::Isometry3d& motion, int n);
Eigen::Isometry3d RepeatMotion(const Eigen::Isometry3d& step, int n);

double ReprojectionErrorSq(const Eigen::Isometry3d& cam_from_world,
                           const Eigen::Vector3d& point_in_world, const Eigen::Vector2d& normalized,
                           double fx, double fy);

// A Gaussian prior on the camera centre (in world), sigma in map units: the
// motion model's prediction, which pins the directions the points leave
// loose (translation against rotation when they cover a small field of view).
struct CentrePrior {
  Eigen::Vector3d centre_in_world = Eigen::Vector3d::Zero();
  double sigma = 0;
};

// Motion-only refinement of cam_from_world with a Huber loss; points fixed.
// weights: per observation 1 / pixel sigma (empty = all 1). prior: optional.
void RefinePose(const std::vector<Eigen::Vector3d>& points_in_world,
                const std::vector<Eigen::Vector2d>& normalized, double fx, double fy,
                double huber_px, int max_iterations, Eigen::Isometry3d* cam_from_world,
                const std::vector<double>& weights = {}, const CentrePrior* prior = nullptr);

struct BaObservation {
  int camera = 0;
  int point = 0;
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();
  double weight = 1;  // 1 / pixel sigma of the keypoint (its pyramid level's scale)
};
// A measured metric depth of a point in a camera (z in that camera, metres):
// anchors the scale of a monocular map to the given depth.
struct BaDepthPrior {
  int camera = 0;
  int point = 0;
  double depth_m = 0;
};
struct BaProblem {
  std::vector<Eigen::Isometry3d> cam_from_world;
  std::vector<char> camera_fixed;
  std::vector<Eigen::Vector3d> points_in_world;
  std::vector<BaObservation> observations;
  std::vector<BaDepthPrior> depth_priors;
  // Relative depth error that costs as much as a huber_px reprojection error.
  double depth_prior_sigma = 0.02;
  // Refined too when set: one factor on fx and fy for every camera (the
  // principal point stays), starting from 1. Self-calibration of the focal length.
  std::optional<double> focal_scale;
};
struct BaSummary {
  bool usable = false;
  double initial_cost = 0;  // Ceres cost (0.5 sum of robustified squared px residuals)
  double final_cost = 0;
  int iterations = 0;
};
// Bundle adjustment of the free cameras and all points, Huber loss on the
// reprojection errors and on the depth priors.
BaSummary BundleAdjust(double fx, double fy, double huber_px, int max_iterations,
                       BaProblem* problem);

}  // namespace s2d::vo
