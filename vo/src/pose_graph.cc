#include "pose_graph.h"

#include "ceres_solve.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>

namespace s2d::vo {

Sim3 Sim3::FromIsometry(const Eigen::Isometry3d& pose, double scale) {
  Sim3 s;
  s.rotation = Eigen::Quaterniond(pose.rotation()).normalized();
  s.translation = pose.translation();
  s.scale = scale;
  return s;
}

Sim3 Sim3::operator*(const Sim3& o) const {
  Sim3 r;
  r.rotation = (rotation * o.rotation).normalized();
  r.translation = scale * (rotation * o.translation) + translation;
  r.scale = scale * o.scale;
  return r;
}

Sim3 Sim3::Inverse() const {
  Sim3 r;
  r.rotation = rotation.conjugate();
  r.scale = 1.0 / scale;
  r.translation = -(r.scale * (r.rotation * translation));
  return r;
}

Eigen::Vector3d Sim3::operator*(const Eigen::Vector3d& x) const {
  return scale * (rotation * x) + translation;
}

Eigen::Isometry3d Sim3::Isometry() const {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = rotation.toRotationMatrix();
  p.translation() = translation;
  return p;
}

namespace {

// Node parameters: quaternion (x, y, z, w as Eigen stores it), translation,
// log scale. Residual of edge (i, j): measured^-1 * S_i^-1 * S_j, which is the
// identity when the estimate agrees with the measurement.
struct EdgeCost {
  EdgeCost(const Sim3& measured, double weight, double translation_unit)
      : inv(measured.Inverse()), w(weight), w_t(weight / translation_unit) {}

  template <class T>
  bool operator()(const T* qi, const T* ti, const T* li, const T* qj, const T* tj, const T* lj,
                  T* r) const {
    using Q = Eigen::Quaternion<T>;
    using V = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Q> Qi(qi), Qj(qj);
    const Eigen::Map<const V> Ti(ti), Tj(tj);
    const T si = exp(li[0]);
    // S_i^-1 * S_j
    const Q qij = Qi.conjugate() * Qj;
    const V tij = (Qi.conjugate() * (Tj - Ti)) / si;
    const T lij = lj[0] - li[0];
    // measured^-1 * (S_i^-1 S_j)
    const Q qm = inv.rotation.cast<T>();
    const Q qe = qm * qij;
    const V te = T(inv.scale) * (qm * tij) + inv.translation.cast<T>();
    const T le = T(std::log(inv.scale)) + lij;
    const T q_xyzw[4] = {qe.w(), qe.x(), qe.y(), qe.z()};  // ceres order: w, x, y, z
    T aa[3];
    ceres::QuaternionToAngleAxis(q_xyzw, aa);
    for (int k = 0; k < 3; ++k) r[k] = T(w) * aa[k];
    for (int k = 0; k < 3; ++k) r[3 + k] = T(w_t) * te[k];
    r[6] = T(w) * le;
    return true;
  }

  Sim3 inv;
  double w, w_t;
};

}  // namespace

PoseGraphSummary OptimizePoseGraph(int max_iterations, PoseGraph* g) {
  PoseGraphSummary out;
  const size_t n = g->world_from_cam.size();
  if (n < 2 || g->edges.empty()) return out;
  std::vector<double> params(8 * n);  // q (4), t (3), log s (1)
  for (size_t k = 0; k < n; ++k) {
    const Sim3& s = g->world_from_cam[k];
    double* p = &params[8 * k];
    const Eigen::Quaterniond q = s.rotation.normalized();
    p[0] = q.x();
    p[1] = q.y();
    p[2] = q.z();
    p[3] = q.w();
    for (int c = 0; c < 3; ++c) p[4 + c] = s.translation[c];
    p[7] = std::log(s.scale);
  }
  ceres::Problem problem;
  for (const PoseGraphEdge& e : g->edges) {
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 7, 4, 3, 1, 4, 3, 1>(
        new EdgeCost(e.j_in_i, e.weight, g->translation_unit));
    double* pi = &params[8 * e.i];
    double* pj = &params[8 * e.j];
    problem.AddResidualBlock(cost, nullptr, pi, pi + 4, pi + 7, pj, pj + 4, pj + 7);
  }
  for (size_t k = 0; k < n; ++k) {
    double* p = &params[8 * k];
    if (!problem.HasParameterBlock(p)) continue;
    problem.SetManifold(p, new ceres::EigenQuaternionManifold);
    if (k < g->fixed.size() && g->fixed[k]) {
      problem.SetParameterBlockConstant(p);
      problem.SetParameterBlockConstant(p + 4);
      problem.SetParameterBlockConstant(p + 7);
    }
  }
  SolveQuietly(ceres::SPARSE_NORMAL_CHOLESKY, max_iterations, &problem, &out);
  if (!out.usable) return out;
  for (size_t k = 0; k < n; ++k) {
    const double* p = &params[8 * k];
    Sim3& s = g->world_from_cam[k];
    s.rotation = Eigen::Quaterniond(p[3], p[0], p[1], p[2]).normalized();
    s.translation = Eigen::Vector3d(p[4], p[5], p[6]);
    s.scale = std::exp(p[7]);
  }
  return out;
}

}  // namespace s2d::vo
