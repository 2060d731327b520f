// The Sim(3) pose graph of loop closing on made-up trajectories.
#include "pose_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace s2d::vo {
namespace {

// Camera centres on a circle of radius 2 m, looking at its centre: `n` nodes
// a full turn apart from the first, so the last comes back next to node 0.
std::vector<Sim3> Circle(int n) {
  std::vector<Sim3> poses;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.translation() = Eigen::Vector3d(2 * std::sin(a), 0, 2 * std::cos(a) - 2);
    poses.push_back(Sim3::FromIsometry(p));
  }
  return poses;
}

double MaxCentreError(const std::vector<Sim3>& a, const std::vector<Sim3>& b) {
  double e = 0;
  for (size_t k = 0; k < a.size(); ++k)
    e = std::max(e, (a[k].translation - b[k].translation).norm());
  return e;
}

TEST(Sim3, ComposesAndInverts) {
  Sim3 a = Sim3::FromIsometry(
      Eigen::Isometry3d(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())), 1.7);
  a.translation = Eigen::Vector3d(0.4, -1, 2);
  const Eigen::Vector3d x(0.3, 0.2, -1.5);
  EXPECT_NEAR(((a.Inverse() * a) * x - x).norm(), 0, 1e-12);
  EXPECT_NEAR((a * x - (1.7 * (a.rotation * x) + a.translation)).norm(), 0, 1e-12);
  EXPECT_NEAR((a * (a * x) - (a * a) * x).norm(), 0, 1e-12);
}

// Odometry whose scale drifts by 0.5 % per step, and one loop edge that
// measures the last node against the first, scale included: the graph pulls
// the whole chain back, not just the last node.
TEST(PoseGraph, LoopEdgeTakesOutAScaleDrift) {
  const int n = 40;
  const std::vector<Sim3> truth = Circle(n);
  std::vector<Sim3> drifted = {truth[0]};
  for (int k = 1; k < n; ++k) {
    Sim3 step = truth[k - 1].Inverse() * truth[k];
    step.translation *= std::pow(1.005, k);
    drifted.push_back(drifted.back() * step);
  }
  PoseGraph g;
  g.world_from_cam = drifted;
  g.fixed.assign(n, 0);
  g.fixed[0] = 1;
  for (int k = 1; k < n; ++k) g.edges.push_back({k - 1, k, drifted[k - 1].Inverse() * drifted[k]});
  // The loop measures the last node's pose and the ratio of its map's scale
  // to the first's (its steps, and so its landmark depths, are 1.005^(n-1) too long).
  Sim3 loop = truth[0].Inverse() * truth[n - 1];
  loop.scale = std::pow(1.005, -(n - 1));
  g.edges.push_back({0, n - 1, loop, 10.0});
  g.translation_unit = 2.0;
  const double before = MaxCentreError(drifted, truth);
  ASSERT_GT(before, 0.2);  // the drift is there to take out
  const PoseGraphSummary s = OptimizePoseGraph(100, &g);
  ASSERT_TRUE(s.usable);
  EXPECT_LT(s.final_cost, 0.01 * s.initial_cost);
  const double after = MaxCentreError(g.world_from_cam, truth);
  EXPECT_LT(after, 0.1 * before) << "before " << before << " m, after " << after << " m";
  // The fixed node stays, the last one lands near its measured pose, and the
  // nodes' scales say how far each frame's map had drifted.
  EXPECT_NEAR((g.world_from_cam[0].translation - truth[0].translation).norm(), 0, 1e-12);
  EXPECT_LT((g.world_from_cam[n - 1].translation - truth[n - 1].translation).norm(), 0.05);
  EXPECT_LT(g.world_from_cam[n - 1].scale, g.world_from_cam[n / 2].scale);
  EXPECT_LT(g.world_from_cam[n / 2].scale, 1.0);
}

TEST(PoseGraph, ConsistentEdgesLeaveThePosesAlone) {
  const std::vector<Sim3> truth = Circle(12);
  PoseGraph g;
  g.world_from_cam = truth;
  g.fixed = {1};
  for (int k = 1; k < 12; ++k) g.edges.push_back({k - 1, k, truth[k - 1].Inverse() * truth[k]});
  g.edges.push_back({0, 11, truth[0].Inverse() * truth[11]});
  ASSERT_TRUE(OptimizePoseGraph(20, &g).usable);
  EXPECT_LT(MaxCentreError(g.world_from_cam, truth), 1e-9);
}

}  // namespace
}  // namespace s2d::vo
