#pragma once
// Internal: the one way the VO runs a Ceres problem (single-threaded, silent),
// shared by bundle adjustment and the loop-closing pose graph.
#include <ceres/ceres.h>

#include <cmath>

namespace s2d::vo {

// Summary: any struct with usable, initial_cost, final_cost and iterations.
template <class Summary>
void SolveQuietly(ceres::LinearSolverType linear_solver, int max_iterations,
                  ceres::Problem* problem, Summary* out) {
  ceres::Solver::Options options;
  options.linear_solver_type = linear_solver;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, problem, &summary);
  out->initial_cost = summary.initial_cost;
  out->final_cost = summary.final_cost;
  out->iterations = static_cast<int>(summary.iterations.size());
  out->usable = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
}

}  // namespace s2d::vo
