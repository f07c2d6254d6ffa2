// The one convergence policy of every problem, and the progress line per iteration.
//
//   CONVERGENCE, USER_SUCCESS: accepted;
//   FAILURE, USER_FAILURE or a non-finite cost: SolveError ("the solver failed: ...");
//   NO_CONVERGENCE (the iteration limit): accepted with a warning when the cost has settled (the last successful
//     step changed it by less than 1e-5 relative: a weakly determined direction may still be moving, which the
//     observability report names), SolveError otherwise.
#pragma once

#include <ceres/ceres.h>

namespace rigcal {

// Interrupted when a signal stopped the solve (core/interrupt.h); SolveError on FAILURE / USER_FAILURE / a
// non-finite final cost (call after every solve).
void ThrowOnFailure(const ceres::Solver::Summary& summary);

// The relative cost change of the last successful step (1 when there is none).
double LastRelativeDecrease(const ceres::Solver::Summary& summary);

// The relative cost change |cost change| / cost of the trial step that stopped a solve on function_tolerance (that
// step is not among summary.iterations: it was not taken), read from the message both engines write ("Function
// tolerance reached. |cost_change|/cost: ..."); -1 when the solve stopped otherwise.
double StoppingRelativeChange(const ceres::Solver::Summary& summary);

// The policy above for the final solve; max_iterations names solver.max_iterations in the messages.
void CheckConvergence(const ceres::Solver::Summary& summary, int max_iterations);

// Prints one line per iteration to stderr (unless quiet).
class ProgressCallback : public ceres::IterationCallback {
 public:
  explicit ProgressCallback(bool quiet) : quiet_(quiet) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override;

 private:
  bool quiet_;
  double last_cost_ = -1;
};

}  // namespace rigcal
