// Relative / absolute pose and bundle adjustment on synthetic correspondences
// with known ground truth.
#include "geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace s2d::vo {
namespace {

constexpr double kFx = 520, kFy = 520;

double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180 / M_PI;
}

// Random vectors with their components drawn in a fixed order. The order in
// which function arguments are evaluated is unspecified (GCC takes them last
// to first, Clang first to last), so Vector3d(n(rng), n(rng), n(rng)) gives
// each compiler other trials. Last to first keeps the trials the tolerances
// below were measured on.
template <class Distribution>
Eigen::Vector3d Draw3(Distribution& d, std::mt19937& rng) {
  const double z = d(rng);
  const double y = d(rng);
  const double x = d(rng);
  return Eigen::Vector3d(x, y, z);
}

template <class Distribution>
Eigen::Vector2d Draw2(Distribution& d, std::mt19937& rng) {
  const double y = d(rng);
  const double x = d(rng);
  return Eigen::Vector2d(x, y);
}

Eigen::Isometry3d RandomPose(std::mt19937& rng, double rot_deg, double trans_m) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d axis = Draw3(n, rng);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(rot_deg * M_PI / 180, axis.normalized()).toRotationMatrix();
  t.translation() = Draw3(n, rng).normalized() * trans_m;
  return t;
}

// Points in front of camera 1 (and of camera 2 for the small motions used here).
std::vector<Eigen::Vector3d> RandomPoints(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> xy(-1.5, 1.5), z(2.0, 6.0);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& x : p) {
    const double depth = z(rng);  // drawn last to first, as in Draw3
    const double y = xy(rng);
    x = Eigen::Vector3d(xy(rng), y, depth);
  }
  return p;
}

// Normalised observation with pixel noise.
Eigen::Vector2d Observe(const Eigen::Isometry3d& cam_from_world, const Eigen::Vector3d& x,
                        std::mt19937& rng, double noise_px) {
  std::normal_distribution<double> n(0, noise_px);
  const Eigen::Vector3d p = cam_from_world * x;
  const Eigen::Vector2d noise = Draw2(n, rng);
  return Eigen::Vector2d(p.x() / p.z() + noise.x() / kFx, p.y() / p.z() + noise.y() / kFy);
}

Eigen::Vector3d Bearing(const Eigen::Vector2d& n) {
  return Eigen::Vector3d(n.x(), n.y(), 1).normalized();
}

// A random far-off observation: an outlier.
Eigen::Vector2d RandomObservation(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  return Draw2(u, rng);
}

// RANSAC settings of the tests: 2 px threshold at the test camera's focal length.
RansacOptions TestRansacOptions() {
  RansacOptions options;
  options.threshold_px = 2.0;
  options.focal_px = kFx;
  return options;
}

TEST(RelativePose, RecoversMotionWithNoiseAndOutliers) {
  std::mt19937 rng(7);
  int trials = 0;
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Isometry3d cam2_from_cam1 = RandomPose(rng, 8, 0.5);
    const auto points = RandomPoints(rng, 300);
    std::vector<Eigen::Vector3d> b1, b2;
    std::vector<char> truth;
    std::uniform_real_distribution<double> u(0, 1);
    for (const auto& x : points) {
      const bool outlier = u(rng) < 0.3;
      b1.push_back(Bearing(Observe(Eigen::Isometry3d::Identity(), x, rng, 0.5)));
      b2.push_back(
          Bearing(outlier ? RandomObservation(rng) : Observe(cam2_from_cam1, x, rng, 0.5)));
      truth.push_back(!outlier);
    }
    const RansacOptions options = TestRansacOptions();
    const RelativePoseResult r = EstimateRelativePose(b1, b2, options);
    ASSERT_TRUE(r.success);
    // 0.5 px noise, baseline / depth ~ 1/8: errors of 0.05 deg typical, 0.3 deg worst seen.
    EXPECT_LT(RotationErrorDeg(r.cam2_from_cam1, cam2_from_cam1), 0.5) << trial;
    const Eigen::Vector3d t_true = cam2_from_cam1.translation().normalized();
    EXPECT_NEAR(std::abs(r.cam2_from_cam1.translation().normalized().dot(t_true)), 1.0, 1e-3)
        << trial;
    // Direction, not just the line: the cheirality check must pick the right sign.
    EXPECT_GT(r.cam2_from_cam1.translation().dot(t_true), 0) << trial;
    int agree = 0, true_inliers = 0, false_inliers = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
      agree += (r.inliers[i] != 0) == (truth[i] != 0);
      true_inliers += truth[i];
      false_inliers += r.inliers[i] && !truth[i];
    }
    // Random outliers can fall on their epipolar line by chance: allow a few.
    EXPECT_GT(agree, 0.95 * truth.size()) << trial;
    EXPECT_LT(false_inliers, 0.05 * truth.size()) << trial;
    EXPECT_GT(r.num_inliers, 0.9 * true_inliers) << trial;
    ++trials;
  }
  EXPECT_EQ(trials, 5);
}

TEST(RelativePose, FailsOnTooFewCorrespondences) {
  std::vector<Eigen::Vector3d> b(5, Eigen::Vector3d::UnitZ());
  RansacOptions options;
  EXPECT_FALSE(EstimateRelativePose(b, b, options).success);
}

TEST(AbsolutePose, RecoversPoseWithNoiseAndOutliers) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Isometry3d cam_from_world = RandomPose(rng, 10, 0.3);
    const auto points = RandomPoints(rng, 200);
    std::vector<Eigen::Vector3d> bearings;
    std::vector<char> truth;
    std::uniform_real_distribution<double> u(0, 1);
    for (const auto& x : points) {
      const bool outlier = u(rng) < 0.3;
      bearings.push_back(
          Bearing(outlier ? RandomObservation(rng) : Observe(cam_from_world, x, rng, 0.5)));
      truth.push_back(!outlier);
    }
    const RansacOptions options = TestRansacOptions();
    const AbsolutePoseResult r = EstimateAbsolutePose(bearings, points, options);
    ASSERT_TRUE(r.success);
    EXPECT_LT(RotationErrorDeg(r.cam_from_world, cam_from_world), 0.3) << trial;
    EXPECT_LT(
        (r.cam_from_world.inverse().translation() - cam_from_world.inverse().translation()).norm(),
        0.03)
        << trial;
    int mismatched = 0;
    for (size_t i = 0; i < truth.size(); ++i) mismatched += (r.inliers[i] != 0) != (truth[i] != 0);
    EXPECT_LT(mismatched, 0.03 * truth.size()) << trial;

    // The motion-only refinement on the inliers lands at least as close.
    std::vector<Eigen::Vector3d> p_in;
    std::vector<Eigen::Vector2d> n_in;
    for (size_t i = 0; i < truth.size(); ++i) {
      if (!r.inliers[i]) continue;
      p_in.push_back(points[i]);
      n_in.push_back(bearings[i].head<2>() / bearings[i].z());
    }
    Eigen::Isometry3d refined = r.cam_from_world;
    RefinePose(p_in, n_in, kFx, kFy, 2.0, 20, &refined);
    EXPECT_LT((refined.inverse().translation() - cam_from_world.inverse().translation()).norm(),
              0.02)
        << trial;
  }
}

// Half the correspondences gross outliers: the adaptive stop still samples
// enough (about 110 of the 500 allowed) to find an all-inlier sample.
TEST(AbsolutePose, HalfOutliers) {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Isometry3d cam_from_world = RandomPose(rng, 10, 0.3);
    const auto points = RandomPoints(rng, 300);
    std::vector<Eigen::Vector3d> bearings;
    for (size_t i = 0; i < points.size(); ++i) {
      bearings.push_back(
          Bearing(i % 2 ? RandomObservation(rng) : Observe(cam_from_world, points[i], rng, 0.5)));
    }
    const RansacOptions options = TestRansacOptions();
    const AbsolutePoseResult r = EstimateAbsolutePose(bearings, points, options);
    ASSERT_TRUE(r.success) << trial;
    EXPECT_LT(RotationErrorDeg(r.cam_from_world, cam_from_world), 0.5) << trial;
    EXPECT_GT(r.num_inliers, 130) << trial;
    EXPECT_LT(r.num_inliers, 160) << trial;
  }
}

// Keypoints of a coarse pyramid level localise worse: with their sigma given,
// the inlier threshold grows with it. Half the points carry 3 px noise (a
// keypoint of scale 2.5); at a 2 px threshold most of them are rejected
// without sigma and kept with it, while gross outliers stay out.
TEST(AbsolutePose, PerPointSigmaWidensTheThresholdOfCoarseKeypoints) {
  std::mt19937 rng(31);
  const Eigen::Isometry3d cam_from_world = RandomPose(rng, 10, 0.3);
  const auto points = RandomPoints(rng, 300);
  std::vector<Eigen::Vector3d> bearings;
  std::vector<double> sigma;
  for (size_t i = 0; i < points.size(); ++i) {
    const int kind = i % 3;  // 0: fine keypoint, 1: coarse keypoint, 2: gross outlier
    bearings.push_back(Bearing(kind == 2   ? RandomObservation(rng)
                               : kind == 1 ? Observe(cam_from_world, points[i], rng, 3.0)
                                           : Observe(cam_from_world, points[i], rng, 0.3)));
    sigma.push_back(kind == 1 ? 2.5 : 1.0);
  }
  const RansacOptions options = TestRansacOptions();
  const AbsolutePoseResult plain = EstimateAbsolutePose(bearings, points, options);
  const AbsolutePoseResult scaled = EstimateAbsolutePose(bearings, points, options, sigma);
  ASSERT_TRUE(plain.success);
  ASSERT_TRUE(scaled.success);
  int coarse_plain = 0, coarse_scaled = 0, outliers_scaled = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (i % 3 == 1) {
      coarse_plain += plain.inliers[i];
      coarse_scaled += scaled.inliers[i];
    }
    if (i % 3 == 2) outliers_scaled += scaled.inliers[i];
  }
  // Of 100, with 3 px noise per axis: within 2 px about 20, within 5 px about 75.
  EXPECT_LT(coarse_plain, 35);
  EXPECT_GT(coarse_scaled, 65);
  EXPECT_LT(outliers_scaled, 5);  // of 100 random bearings
  EXPECT_LT(RotationErrorDeg(scaled.cam_from_world, cam_from_world), 0.5);
  // A sigma list of the wrong length is refused, not read out of bounds.
  EXPECT_FALSE(EstimateAbsolutePose(bearings, points, options, {1.0, 2.0}).success);
}

// Motion-only refinement alone: from a pose several degrees and centimetres
// off, exact without noise, and with noise the Huber loss keeps 10 % gross
// outliers from pulling it away.
TEST(RefinePose, ConvergesFromAPerturbedPose) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Isometry3d cam_from_world = RandomPose(rng, 10, 0.3);
    const auto points = RandomPoints(rng, 150);
    const Eigen::Isometry3d start = RandomPose(rng, 3, 0.05) * cam_from_world;
    std::vector<Eigen::Vector2d> exact, noisy;
    std::vector<double> weights;
    std::uniform_real_distribution<double> u(0, 1);
    for (const auto& x : points) {
      exact.push_back(Observe(cam_from_world, x, rng, 0));
      noisy.push_back(u(rng) < 0.1 ? RandomObservation(rng) : Observe(cam_from_world, x, rng, 0.5));
      weights.push_back(u(rng) < 0.5 ? 1.0 : 1 / 1.44);  // two pyramid levels
    }
    Eigen::Isometry3d refined = start;
    RefinePose(points, exact, kFx, kFy, 2.0, 20, &refined, weights);
    EXPECT_LT(RotationErrorDeg(refined, cam_from_world), 1e-4) << trial;
    EXPECT_LT((refined.translation() - cam_from_world.translation()).norm(), 1e-5) << trial;

    refined = start;
    RefinePose(points, noisy, kFx, kFy, 2.0, 20, &refined, weights);
    EXPECT_LT(RotationErrorDeg(refined, cam_from_world), 0.2) << trial;
    EXPECT_LT((refined.inverse().translation() - cam_from_world.inverse().translation()).norm(),
              0.02)
        << trial;
    EXPECT_LT(refined.linear().determinant() - 1, 1e-9);

    // Too few points or mismatched inputs leave the pose untouched.
    Eigen::Isometry3d untouched = start;
    RefinePose({points.begin(), points.begin() + 3}, {noisy.begin(), noisy.begin() + 3}, kFx, kFy,
               2.0, 20, &untouched);
    EXPECT_TRUE(untouched.isApprox(start));
  }
}

// The centre prior: negligible when wide, binding when tight (the solver then
// lands on the prior's centre, which needs its Jacobian right), and it holds
// the translation that points in a small field of view leave loose.
TEST(RefinePose, CentrePriorPullsOnlyWhereThePointsLeaveThePoseLoose) {
  std::mt19937 rng(21);
  const Eigen::Isometry3d cam_from_world = RandomPose(rng, 10, 0.3);
  const Eigen::Vector3d centre = cam_from_world.inverse().translation();
  const auto points = RandomPoints(rng, 150);
  std::vector<Eigen::Vector2d> exact;
  for (const auto& x : points) exact.push_back(Observe(cam_from_world, x, rng, 0));
  const Eigen::Isometry3d start = RandomPose(rng, 2, 0.03) * cam_from_world;

  CentrePrior wide{centre + Eigen::Vector3d(0.05, -0.03, 0.02), 1e3};
  Eigen::Isometry3d refined = start;
  RefinePose(points, exact, kFx, kFy, 2.0, 20, &refined, {}, &wide);
  EXPECT_LT((refined.inverse().translation() - centre).norm(), 1e-5);

  CentrePrior tight{centre + Eigen::Vector3d(0.05, -0.03, 0.02), 1e-6};
  refined = start;
  RefinePose(points, exact, kFx, kFy, 2.0, 50, &refined, {}, &tight);
  EXPECT_LT((refined.inverse().translation() - tight.centre_in_world).norm(), 1e-4);

  // A 10 x 10 cm patch 4 m away, 1 px noise: translation and rotation trade
  // off. With the true centre as a 5 mm prior the centre error is smaller.
  std::uniform_real_distribution<double> patch(-0.05, 0.05);
  std::vector<double> without, with;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d truth = RandomPose(rng, 3, 0.1);
    const Eigen::Vector3d c = truth.inverse().translation();
    std::vector<Eigen::Vector3d> world;
    std::vector<Eigen::Vector2d> seen;
    for (int i = 0; i < 60; ++i) {
      const double y = patch(rng);
      const Eigen::Vector3d in_cam(patch(rng), y, 4.0);
      world.push_back(truth.inverse() * in_cam);
      seen.push_back(Observe(truth, world.back(), rng, 1.0));
    }
    const Eigen::Isometry3d guess = RandomPose(rng, 0.5, 0.01) * truth;
    Eigen::Isometry3d a = guess, b = guess;
    RefinePose(world, seen, kFx, kFy, 2.0, 20, &a);
    CentrePrior prior{c, 0.005};
    RefinePose(world, seen, kFx, kFy, 2.0, 20, &b, {}, &prior);
    without.push_back((a.inverse().translation() - c).norm());
    with.push_back((b.inverse().translation() - c).norm());
  }
  std::sort(without.begin(), without.end());
  std::sort(with.begin(), with.end());
  EXPECT_LT(with[10], 0.5 * without[10]) << "median centre error with " << with[10] << " m, without "
                                         << without[10] << " m";
}

// Every 5th observation 50 px off in a random direction: the Huber loss keeps
// the pose within 0.15 deg / 8 mm (measured at most 0.07 deg / 4 mm); a plain
// least-squares fit lands 0.4-1.0 deg / 11-55 mm off on these trials.
TEST(RefinePose, HuberLossResistsGrossOutliers) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI);
  for (int trial = 0; trial < 8; ++trial) {
    const Eigen::Isometry3d cam_from_world = RandomPose(rng, 10, 0.3);
    const auto points = RandomPoints(rng, 150);
    const Eigen::Isometry3d start = RandomPose(rng, 2, 0.03) * cam_from_world;
    std::vector<Eigen::Vector2d> observed;
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d n = Observe(cam_from_world, points[i], rng, 0.5);
      if (i % 5 == 0) {
        const double a = angle(rng);
        n += 50 * Eigen::Vector2d(std::cos(a) / kFx, std::sin(a) / kFy);
      }
      observed.push_back(n);
    }
    Eigen::Isometry3d refined = start;
    RefinePose(points, observed, kFx, kFy, 2.0, 20, &refined);
    EXPECT_LT(RotationErrorDeg(refined, cam_from_world), 0.15) << trial;
    EXPECT_LT((refined.inverse().translation() - cam_from_world.inverse().translation()).norm(),
              0.008)
        << trial;
  }
}

TEST(Triangulate, ExactWithoutNoise) {
  std::mt19937 rng(3);
  const Eigen::Isometry3d c1 = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d c2 = RandomPose(rng, 5, 0.4);
  for (const auto& x : RandomPoints(rng, 50)) {
    Eigen::Vector3d y;
    ASSERT_TRUE(Triangulate(c1, c2, Observe(c1, x, rng, 0), Observe(c2, x, rng, 0), &y));
    EXPECT_LT((x - y).norm(), 1e-6);
    EXPECT_GT(ParallaxAngle(c1, c2, x), 0);
  }
}

// COLMAP-style: perturb poses and points, solve, compare with ground truth.
TEST(BundleAdjustment, PerturbedProblemConvergesBack) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  BaProblem gt;
  for (int c = 0; c < 6; ++c) {
    Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
    world_from_cam.translation() = Eigen::Vector3d(0.15 * c, 0.02 * n(rng), 0.05 * c);
    world_from_cam.linear() =
        Eigen::AngleAxisd(0.03 * c, Eigen::Vector3d::UnitY()).toRotationMatrix();
    gt.cam_from_world.push_back(world_from_cam.inverse());
    gt.camera_fixed.push_back(c < 2);  // two fixed cameras fix gauge and scale
  }
  gt.points_in_world = RandomPoints(rng, 200);
  for (size_t p = 0; p < gt.points_in_world.size(); ++p) {
    for (int c = 0; c < 6; ++c) {
      gt.observations.push_back(
          {c, static_cast<int>(p), Observe(gt.cam_from_world[c], gt.points_in_world[p], rng, 0)});
    }
  }
  // Cost at ground truth is ~0.
  BaProblem at_gt = gt;
  const BaSummary s0 = BundleAdjust(kFx, kFy, 2.0, 5, &at_gt);
  ASSERT_TRUE(s0.usable);
  EXPECT_LT(s0.initial_cost, 1e-12);

  BaProblem perturbed = gt;
  for (int c = 2; c < 6; ++c) {
    perturbed.cam_from_world[c].translation() += 0.02 * Draw3(n, rng);
    perturbed.cam_from_world[c].linear() =
        Eigen::AngleAxisd(0.01, Draw3(n, rng).normalized())
            .toRotationMatrix() *
        perturbed.cam_from_world[c].linear();
  }
  for (auto& x : perturbed.points_in_world) x += 0.05 * Draw3(n, rng);
  const BaSummary s = BundleAdjust(kFx, kFy, 2.0, 50, &perturbed);
  ASSERT_TRUE(s.usable);
  EXPECT_GT(s.initial_cost, 1.0);
  EXPECT_LT(s.final_cost, 1e-8);
  for (int c = 0; c < 6; ++c) {
    EXPECT_LT((perturbed.cam_from_world[c].inverse().translation() -
               gt.cam_from_world[c].inverse().translation())
                  .norm(),
              1e-5)
        << c;
    EXPECT_LT(RotationErrorDeg(perturbed.cam_from_world[c], gt.cam_from_world[c]), 1e-4) << c;
  }
  double max_point_error = 0;
  for (size_t p = 0; p < gt.points_in_world.size(); ++p) {
    max_point_error =
        std::max(max_point_error, (perturbed.points_in_world[p] - gt.points_in_world[p]).norm());
  }
  EXPECT_LT(max_point_error, 1e-4);
}

TEST(BundleAdjustment, RobustToAnOutlierObservation) {
  std::mt19937 rng(9);
  BaProblem gt;
  for (int c = 0; c < 4; ++c) {
    Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
    world_from_cam.translation() = Eigen::Vector3d(0.2 * c, 0, 0);
    gt.cam_from_world.push_back(world_from_cam.inverse());
    gt.camera_fixed.push_back(c < 2);
  }
  gt.points_in_world = RandomPoints(rng, 100);
  for (size_t p = 0; p < gt.points_in_world.size(); ++p) {
    for (int c = 0; c < 4; ++c) {
      gt.observations.push_back(
          {c, static_cast<int>(p), Observe(gt.cam_from_world[c], gt.points_in_world[p], rng, 0.3)});
    }
  }
  for (int k = 0; k < 10; ++k)
    gt.observations[4 * k * 7 + 3].normalized += Eigen::Vector2d(0.05, -0.04);
  BaProblem solved = gt;
  solved.cam_from_world[3].translation() += Eigen::Vector3d(0.01, 0.02, -0.01);
  ASSERT_TRUE(BundleAdjust(kFx, kFy, 2.0, 50, &solved).usable);
  EXPECT_LT((solved.cam_from_world[3].translation() - gt.cam_from_world[3].translation()).norm(),
            5e-3);
}

// Only the first camera fixed: the reprojections leave the scale free, the
// first camera's noisy measured depths pull a map built 15 % too large back to
// metric. (Gross depth outliers, as at depth edges, are the caller's to drop.)
TEST(BundleAdjustment, DepthPriorsFixTheScale) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 1);
  BaProblem gt;
  for (int c = 0; c < 4; ++c) {
    Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
    world_from_cam.translation() = Eigen::Vector3d(0.1 * c, 0.01 * c, 0.03 * c);
    gt.cam_from_world.push_back(world_from_cam.inverse());
    gt.camera_fixed.push_back(c == 0);
  }
  gt.points_in_world = RandomPoints(rng, 150);
  for (size_t p = 0; p < gt.points_in_world.size(); ++p) {
    for (int c = 0; c < 4; ++c) {
      gt.observations.push_back(
          {c, static_cast<int>(p), Observe(gt.cam_from_world[c], gt.points_in_world[p], rng, 0.3)});
    }
  }
  BaProblem scaled = gt;
  for (int c = 1; c < 4; ++c) scaled.cam_from_world[c].translation() *= 1.15;
  for (auto& x : scaled.points_in_world) x *= 1.15;
  BaProblem without = scaled;
  ASSERT_TRUE(BundleAdjust(kFx, kFy, 2.0, 50, &without).usable);
  const double gt_baseline = gt.cam_from_world[3].inverse().translation().norm();
  // Without priors nothing measures the scale: it stays where it started.
  EXPECT_GT(without.cam_from_world[3].inverse().translation().norm() / gt_baseline, 1.10);
  for (size_t p = 0; p < gt.points_in_world.size(); ++p) {
    // Camera 0 is the world frame; 2 % depth noise.
    const double depth = gt.points_in_world[p].z() * (1 + 0.02 * noise(rng));
    scaled.depth_priors.push_back({0, static_cast<int>(p), depth});
  }
  ASSERT_TRUE(BundleAdjust(kFx, kFy, 2.0, 50, &scaled).usable);
  EXPECT_NEAR(scaled.cam_from_world[3].inverse().translation().norm() / gt_baseline, 1.0, 0.01);
  double mean_point_error = 0;  // relative to depth
  for (size_t p = 0; p < gt.points_in_world.size(); ++p) {
    mean_point_error +=
        (scaled.points_in_world[p] - gt.points_in_world[p]).norm() / gt.points_in_world[p].z();
  }
  EXPECT_LT(mean_point_error / gt.points_in_world.size(), 0.02);
}

// Pixels seen through a 640 px lens, normalised as if it were 600 px: with the
// focal scale free the BA finds the factor, 640 / 600, and the true map.
// Cameras that turn as they move make the focal length observable.
TEST(BundleAdjustment, FreeFocalScaleFindsTheLensThePixelsCameThrough) {
  std::mt19937 rng(13);
  const double given = 600, truth = 640;
  BaProblem problem;
  for (int c = 0; c < 6; ++c) {
    Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
    world_from_cam.translation() = Eigen::Vector3d(0.12 * c, 0.03 * c, 0.02 * c);
    world_from_cam.linear() = (Eigen::AngleAxisd(0.06 * c, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.04 * c, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    problem.cam_from_world.push_back(world_from_cam.inverse());
    problem.camera_fixed.push_back(c < 2);
  }
  problem.points_in_world = RandomPoints(rng, 200);
  const std::vector<Eigen::Isometry3d> true_cameras = problem.cam_from_world;
  const std::vector<Eigen::Vector3d> true_points = problem.points_in_world;
  for (size_t p = 0; p < true_points.size(); ++p) {
    for (int c = 0; c < 6; ++c) {
      const Eigen::Vector2d n = Observe(true_cameras[c], true_points[p], rng, 0);
      problem.observations.push_back({c, static_cast<int>(p), n * truth / given});
    }
  }
  BaProblem fixed_focal = problem;  // the wrong lens leaves residuals no pose explains
  const BaSummary with_given = BundleAdjust(given, given, 2.0, 100, &fixed_focal);
  ASSERT_TRUE(with_given.usable);
  EXPECT_GT(with_given.final_cost, 1e-3);
  EXPECT_FALSE(fixed_focal.focal_scale.has_value());
  problem.focal_scale = 1.0;
  const BaSummary s = BundleAdjust(given, given, 2.0, 100, &problem);
  ASSERT_TRUE(s.usable);
  EXPECT_NEAR(*problem.focal_scale, truth / given, 1e-4);
  EXPECT_LT(s.final_cost, 1e-8);
  for (int c = 0; c < 6; ++c)
    EXPECT_LT(RotationErrorDeg(problem.cam_from_world[c], true_cameras[c]), 1e-3) << c;
  for (size_t p = 0; p < true_points.size(); ++p)
    EXPECT_LT((problem.points_in_world[p] - true_points[p]).norm(), 1e-4) << p;
}

}  // namespace
}  // namespace s2d::vo
