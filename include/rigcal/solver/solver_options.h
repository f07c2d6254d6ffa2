// The `solver:` keys every configuration shares (ReadSolverKeys in joint_config.h: max_iterations, threads and
// the three tolerances) into Ceres' options, with Ceres' own log silenced (rigcal prints its progress itself), and
// one solve under the layer's convergence policy (problem/convergence.h).
#pragma once

#include <ceres/ceres.h>

namespace rigcal {

// problem/convergence.h (declared here, not included: joint_solver.cc has a ProgressCallback of its own).
void ThrowOnFailure(const ceres::Solver::Summary& summary);
void CheckConvergence(const ceres::Solver::Summary& summary, int max_iterations);

template <class Config>
void ApplySolverKeys(const Config& c, ceres::Solver::Options* so) {
  so->max_num_iterations = c.max_iterations;
  so->num_threads = c.threads;
  so->function_tolerance = c.function_tolerance;
  so->gradient_tolerance = c.gradient_tolerance;
  so->parameter_tolerance = c.parameter_tolerance;
  so->logging_type = ceres::SILENT;
}

// Levenberg-Marquardt on `problem` with the configuration's solver keys and the given linear solver; SolveError
// on a failure, and on NO_CONVERGENCE unless the cost had settled (CheckConvergence).
template <class Config>
ceres::Solver::Summary SolveWithSolverKeys(const Config& c, ceres::LinearSolverType linear, ceres::Problem* problem) {
  ceres::Solver::Options so;
  so.linear_solver_type = linear;
  ApplySolverKeys(c, &so);
  ceres::Solver::Summary sum;
  ceres::Solve(so, problem, &sum);
  ThrowOnFailure(sum);
  CheckConvergence(sum, c.max_iterations);
  return sum;
}

}  // namespace rigcal
