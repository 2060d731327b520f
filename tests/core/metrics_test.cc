#include "s2d/core/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "s2d/core/error.h"
#include "s2d/core/pose.h"

namespace s2d {
namespace {

cv::Mat Row(std::initializer_list<float> v) {
  cv::Mat m(1, static_cast<int>(v.size()), CV_32F);
  int i = 0;
  for (float x : v) m.at<float>(0, i++) = x;
  return m;
}

TEST(DepthMetrics, HandComputedValues) {
  // Valid pairs (pred, gt): (1, 2), (2, 2), (3, 4); the last pixel has no gt.
  const cv::Mat pred = Row({1, 2, 3, 7});
  const cv::Mat gt = Row({2, 2, 4, 0});
  const DepthMetrics m = ComputeDepthMetrics(pred, gt);
  EXPECT_EQ(m.valid_pixels, 3u);
  EXPECT_NEAR(m.rmse, std::sqrt(2.0 / 3.0), 1e-12);
  EXPECT_NEAR(m.mae, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.rel, (0.5 + 0 + 0.25) / 3, 1e-12);
  EXPECT_NEAR(m.lg10, (std::log10(2.0) + std::log10(4.0 / 3.0)) / 3, 1e-12);
  EXPECT_NEAR(m.imae, (0.5 + 1.0 / 12) / 3, 1e-12);
  EXPECT_NEAR(m.irmse, std::sqrt((0.25 + 1.0 / 144) / 3), 1e-12);
  // Ratios 2, 1, 4/3 against 1.25, 1.5625, 1.953125.
  EXPECT_NEAR(m.delta1, 1.0 / 3, 1e-12);
  EXPECT_NEAR(m.delta2, 2.0 / 3, 1e-12);
  EXPECT_NEAR(m.delta3, 2.0 / 3, 1e-12);
}

TEST(DepthMetrics, NonPositivePredictionIsClampedNotNan) {
  const DepthMetrics m = ComputeDepthMetrics(Row({-1, 0}), Row({1, 1}));
  EXPECT_EQ(m.valid_pixels, 2u);
  EXPECT_TRUE(std::isfinite(m.lg10));
  EXPECT_NEAR(m.lg10, 3.0, 1e-9);  // |log10(1e-3) - log10(1)|
  EXPECT_NEAR(m.imae, 999.0, 1e-6);
  EXPECT_NEAR(m.mae, 1.5, 1e-12);  // linear metrics use the raw prediction
  EXPECT_EQ(m.delta3, 0.0);
}

TEST(DepthMetrics, MaskAndEmpty) {
  const cv::Mat pred = Row({1, 5});
  const cv::Mat gt = Row({1, 1});
  cv::Mat mask = (cv::Mat_<uint8_t>(1, 2) << 255, 0);
  const DepthMetrics m = ComputeDepthMetrics(pred, gt, mask);
  EXPECT_EQ(m.valid_pixels, 1u);
  EXPECT_EQ(m.rmse, 0.0);
  EXPECT_EQ(ComputeDepthMetrics(pred, Row({0, 0})).valid_pixels, 0u);
  EXPECT_THROW(ComputeDepthMetrics(Row({1, 2, 3}), gt), Error);
}

TEST(DepthMetrics, AverageIsMeanOfPerImageValues) {
  DepthMetricsAverage avg;
  avg.Add(ComputeDepthMetrics(Row({2}), Row({1})));  // rmse 1, one pixel
  cv::Mat pred(10, 10, CV_32F, cv::Scalar(4)), gt(10, 10, CV_32F, cv::Scalar(1));
  avg.Add(ComputeDepthMetrics(pred, gt));            // rmse 3, 100 pixels
  avg.Add(ComputeDepthMetrics(Row({2}), Row({0})));  // no valid pixel: skipped
  EXPECT_EQ(avg.count(), 2u);
  EXPECT_NEAR(avg.Mean().rmse, 2.0, 1e-12);  // pooled would be ~2.98
  EXPECT_NEAR(avg.Mean().rel, 2.0, 1e-12);
}

Trajectory Stamps(std::initializer_list<double> t) {
  Trajectory out;
  for (double x : t) out.push_back({x, Eigen::Isometry3d::Identity()});
  return out;
}

TEST(AssociateByTimestamp, NearestWithinWindowEachUsedOnce) {
  const Trajectory gt = Stamps({0.0, 1.0, 2.0, 3.0});
  const Trajectory est = Stamps({2.005, 0.01, 1.03, 1.99, 3.015, 3.016});
  const auto m = AssociateByTimestamp(gt, est, 0.02);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0], std::make_pair(size_t{0}, size_t{1}));
  EXPECT_EQ(m[1], std::make_pair(size_t{2}, size_t{0}));  // 2.005 beats 1.99
  EXPECT_EQ(m[2], std::make_pair(size_t{3}, size_t{4}));
}

Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

TEST(AlignUmeyama, RecoversKnownSimilarity) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2, 2);
  Similarity3 truth;
  truth.scale = 2.5;
  truth.rotation = RandomRotation(rng);
  truth.translation = Eigen::Vector3d(0.3, -1.2, 4.0);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 20; ++i) {
    src.emplace_back(u(rng), u(rng), u(rng));
    dst.push_back(truth(src.back()));
  }
  const Similarity3 s = AlignUmeyama(src, dst, true);
  EXPECT_NEAR(s.scale, 2.5, 1e-9);
  EXPECT_LT((s.rotation - truth.rotation).norm(), 1e-9);
  EXPECT_LT((s.translation - truth.translation).norm(), 1e-9);
  const Similarity3 se3 = AlignUmeyama(src, dst, false);
  EXPECT_EQ(se3.scale, 1.0);
  EXPECT_NEAR(se3.rotation.determinant(), 1.0, 1e-9);
  EXPECT_THROW(AlignUmeyama({src[0], src[1]}, {dst[0], dst[1]}, true), Error);
}

// A smooth hand-held-like ground-truth trajectory, 100 poses at 30 Hz.
Trajectory MakeGroundTruth() {
  Trajectory gt;
  for (int i = 0; i < 100; ++i) {
    const double t = i / 30.0;
    StampedPose p;
    p.timestamp = 100 + t;
    p.world_from_cam.linear() =
        Eigen::AngleAxisd(0.3 * std::sin(t), Eigen::Vector3d::UnitY()).toRotationMatrix() *
        Eigen::AngleAxisd(0.1 * t, Eigen::Vector3d::UnitX()).toRotationMatrix();
    p.world_from_cam.translation() = Eigen::Vector3d(std::cos(t), 0.2 * std::sin(2 * t), 0.5 * t);
    gt.push_back(p);
  }
  return gt;
}

TEST(EvaluateTrajectory, Sim3TransformedTrajectoryAlignsBack) {
  std::mt19937 rng(11);
  const Trajectory gt = MakeGroundTruth();
  // est = S * gt with S a known similarity: est positions s R p + t, est rotations R Rgt.
  const double s = 0.37;
  const Eigen::Matrix3d r = RandomRotation(rng);
  const Eigen::Vector3d t(5, -3, 2);
  Trajectory est;
  for (const StampedPose& p : gt) {
    StampedPose e;
    e.timestamp = p.timestamp + 0.004;  // association jitter inside 0.02 s
    e.world_from_cam.linear() = r * p.world_from_cam.linear();
    e.world_from_cam.translation() = s * r * p.world_from_cam.translation() + t;
    est.push_back(e);
  }
  const TrajectoryErrors err = EvaluateTrajectory(gt, est, 5);
  EXPECT_EQ(err.matched_poses, 100u);
  EXPECT_LT(err.ate_sim3_rmse, 1e-9);
  EXPECT_NEAR(err.sim3_scale, 1 / s, 1e-9);
  EXPECT_LT(err.rpe_trans_rmse, 1e-9);
  EXPECT_LT(err.rpe_rot_rmse_deg, 1e-5);
  EXPECT_GT(err.ate_se3_rmse, 0.1);  // without scale the alignment cannot fit
  // The same relative rotations: a gain of 1 about the axes the camera turns.
  EXPECT_NEAR(err.rotation_gain_all, 1, 1e-9);
  EXPECT_NEAR(err.rotation_gain.x(), 1, 1e-9);
  EXPECT_NEAR(err.rotation_gain.y(), 1, 1e-9);
  double length = 0;
  for (size_t i = 1; i < gt.size(); ++i) {
    length += (gt[i].world_from_cam.translation() - gt[i - 1].world_from_cam.translation()).norm();
  }
  EXPECT_NEAR(err.gt_path_length, length, 1e-9);
}

// An estimate that pans 10 % too little about the camera's y (what a focal
// length 10 % too long gives) has a y gain of 0.9, in any world frame.
TEST(EvaluateTrajectory, RotationGainIsHowMuchOfEachTurnTheEstimateMakes) {
  std::mt19937 rng(5);
  const Eigen::Matrix3d world = RandomRotation(rng);
  Trajectory gt, est;
  for (int i = 0; i < 60; ++i) {
    const double pan = 0.5 * std::sin(i / 10.0);
    StampedPose g;
    g.timestamp = i / 30.0;
    g.world_from_cam.linear() = Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitY()).toRotationMatrix();
    g.world_from_cam.translation() = Eigen::Vector3d(0.01 * i, 0, 0);
    StampedPose e = g;
    e.world_from_cam.linear() =
        world * Eigen::AngleAxisd(0.9 * pan, Eigen::Vector3d::UnitY()).toRotationMatrix();
    e.world_from_cam.translation() = world * g.world_from_cam.translation();
    gt.push_back(g);
    est.push_back(e);
  }
  const TrajectoryErrors err = EvaluateTrajectory(gt, est);
  EXPECT_EQ(err.rotation_delta, 15);
  EXPECT_NEAR(err.rotation_gain.y(), 0.9, 1e-9);
  EXPECT_NEAR(err.rotation_gain_all, 0.9, 1e-9);
  EXPECT_EQ(err.rotation_gain.x(), 0);  // no turn about x to measure
  // Too few poses for one pair: no gain.
  const Trajectory few_gt(gt.begin(), gt.begin() + 10), few_est(est.begin(), est.begin() + 10);
  EXPECT_EQ(EvaluateTrajectory(few_gt, few_est).rotation_gain_all, 0);
}

TEST(EvaluateTrajectory, NoisyPositionsGiveNoiseSizedAte) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.01);
  const Trajectory gt = MakeGroundTruth();
  Trajectory est = gt;
  for (StampedPose& p : est)
    p.world_from_cam.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const TrajectoryErrors err = EvaluateTrajectory(gt, est, 1);
  const double expected = 0.01 * std::sqrt(3.0);
  EXPECT_GT(err.ate_sim3_rmse, 0.7 * expected);
  EXPECT_LT(err.ate_sim3_rmse, 1.1 * expected);  // alignment absorbs a little
  EXPECT_GE(err.ate_se3_rmse, err.ate_sim3_rmse - 1e-12);
  EXPECT_NEAR(err.sim3_scale, 1.0, 0.02);
  // Relative translation error of two independent noisy positions: sqrt(2) x.
  EXPECT_NEAR(err.rpe_trans_rmse, std::sqrt(2.0) * expected, 0.3 * expected);
}

// A perfect trajectory of a camera a few centimetres from the one the ground
// truth follows shows scale drift when the rig turns (the kitchen_sequence
// trap: a Kinect's colour and depth cameras); evaluated against the ground
// truth brought to that camera, it shows none.
TEST(EvaluateTrajectory, CameraOffsetLooksLikeScaleDriftUntilTheGroundTruthIsMoved) {
  Trajectory gt;
  for (int i = 0; i < 300; ++i) {
    // Slow sideways motion; the middle 100 frames turn a quarter turn and barely move.
    const double turn = i < 100 ? 0 : i < 200 ? 0.5 * M_PI * (i - 100) / 100 : 0.5 * M_PI;
    const double x = i < 100   ? 0.004 * i
                     : i < 200 ? 0.4 + 0.0005 * (i - 100)
                               : 0.45 + 0.004 * (i - 200);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitY()));
    gt.push_back({i / 30.0, PoseFromTq(Eigen::Vector3d(x, 0, 0.001 * i), q)});
  }
  const Eigen::Vector3d offset(-0.025, 0, 0);
  const Trajectory colour_camera = OffsetCameraTrajectory(gt, offset);
  const TrajectoryErrors against_depth_camera = EvaluateTrajectory(gt, colour_camera);
  ASSERT_EQ(against_depth_camera.window_scales.size(), 3u);
  EXPECT_GT(against_depth_camera.scale_drift, 0.1);
  const TrajectoryErrors against_moved = EvaluateTrajectory(colour_camera, colour_camera);
  EXPECT_LT(against_moved.scale_drift, 1e-9);
  EXPECT_LT(against_moved.ate_se3_rmse, 1e-9);
}

TEST(EvaluateTrajectory, TooFewMatchesThrows) {
  const Trajectory gt = MakeGroundTruth();
  Trajectory est = gt;
  for (StampedPose& p : est) p.timestamp += 1000;
  EXPECT_THROW(EvaluateTrajectory(gt, est), Error);
}

}  // namespace
}  // namespace s2d
