// The `solver:` keys every configuration shares (ReadSolverKeys in joint_config.h: max_iterations, threads and
// the three tolerances) into Ceres' options, with Ceres' own log silenced (rigcal prints its progress itself).
#pragma once

#include <ceres/ceres.h>

#include <string>

#include "rigcal/core/interrupt.h"

namespace rigcal {

// Ends the solve at the first iteration after SIGINT / SIGTERM (Ceres then reports USER_FAILURE); the
// ThrowIfInterrupted after each ceres::Solve turns that into rigcal::Interrupted. Stateless: one instance serves
// every solver and thread.
class InterruptCallback : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& it) override {
    if (!InterruptRequested()) return ceres::SOLVER_CONTINUE;
    NoteActivity("at solver iteration " + std::to_string(it.iteration) + ", cost " + std::to_string(it.cost));
    return ceres::SOLVER_ABORT;
  }
  static InterruptCallback* Shared() {
    static InterruptCallback cb;
    return &cb;
  }
};

template <class Config>
void ApplySolverKeys(const Config& c, ceres::Solver::Options* so) {
  so->max_num_iterations = c.max_iterations;
  so->num_threads = c.threads;
  so->function_tolerance = c.function_tolerance;
  so->gradient_tolerance = c.gradient_tolerance;
  so->parameter_tolerance = c.parameter_tolerance;
  so->logging_type = ceres::SILENT;
  so->callbacks.push_back(InterruptCallback::Shared());
}

}  // namespace rigcal
