#include "rigcal/problem/convergence.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rigcal/core/error.h"
#include "rigcal/core/interrupt.h"

namespace rigcal {

void ThrowOnFailure(const ceres::Solver::Summary& summary) {
  // A SIGINT / SIGTERM aborts the solve at the next iteration (solver_options.h): that is an interruption, not a
  // failure (exit 130 / 143, core/interrupt.h).
  ThrowIfInterrupted(LastActivity().empty() ? "the solve" : LastActivity());
  if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE ||
      !std::isfinite(summary.final_cost))
    throw SolveError("the solver failed: " + summary.message);
}

double LastRelativeDecrease(const ceres::Solver::Summary& summary) {
  for (auto it = summary.iterations.rbegin(); it != summary.iterations.rend(); ++it) {
    if (!it->step_is_successful || it->iteration == 0) continue;
    return std::abs(it->cost_change) / std::max(1e-300, it->cost + it->cost_change);
  }
  return 1.0;
}

double StoppingRelativeChange(const ceres::Solver::Summary& summary) {
  static const char kKey[] = "|cost_change|/cost: ";
  if (summary.termination_type != ceres::CONVERGENCE || summary.message.rfind("Function tolerance reached", 0) != 0)
    return -1;
  const size_t at = summary.message.find(kKey);
  if (at == std::string::npos) return -1;
  const char* from = summary.message.c_str() + at + sizeof kKey - 1;
  char* end = nullptr;
  const double v = std::strtod(from, &end);
  return end != from && std::isfinite(v) && v >= 0 ? v : -1;
}

void CheckConvergence(const ceres::Solver::Summary& summary, int max_iterations) {
  ThrowOnFailure(summary);
  if (summary.termination_type != ceres::NO_CONVERGENCE) return;
  const double last_rel = LastRelativeDecrease(summary);
  if (!(last_rel < 1e-5))
    throw SolveError("no convergence within " + std::to_string(max_iterations) +
                     " iterations (solver.max_iterations); final cost " + std::to_string(summary.final_cost));
  std::fprintf(stderr,
               "warning: stopped at solver.max_iterations = %d with the cost settled (last relative "
               "decrease %.1e); weakly determined parameters may not have settled (see the observability "
               "warnings)\n",
               max_iterations, last_rel);
}

ceres::CallbackReturnType ProgressCallback::operator()(const ceres::IterationSummary& s) {
  if (!quiet_) {
    const double rel = last_cost_ > 0 ? (last_cost_ - s.cost) / last_cost_ : 0.0;
    std::fprintf(stderr, "solve: iter %3d  cost %.6e  rel.decrease %+.3e  |step| %.2e  %s  %.1f s\n", s.iteration,
                 s.cost, rel, s.step_norm, s.step_is_successful ? "ok" : "rejected", s.cumulative_time_in_seconds);
  }
  if (s.step_is_successful || s.iteration == 0) last_cost_ = s.cost;
  return ceres::SOLVER_CONTINUE;
}

}  // namespace rigcal
