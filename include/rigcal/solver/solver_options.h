// The `solver:` keys every configuration shares (ReadSolverKeys in joint_config.h: max_iterations, threads and
// the three tolerances) into Ceres' options, with Ceres' own log silenced (rigcal prints its progress itself).
#pragma once

#include <ceres/ceres.h>

namespace rigcal {

template <class Config>
void ApplySolverKeys(const Config& c, ceres::Solver::Options* so) {
  so->max_num_iterations = c.max_iterations;
  so->num_threads = c.threads;
  so->function_tolerance = c.function_tolerance;
  so->gradient_tolerance = c.gradient_tolerance;
  so->parameter_tolerance = c.parameter_tolerance;
  so->logging_type = ceres::SILENT;
}

}  // namespace rigcal
