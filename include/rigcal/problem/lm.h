// Levenberg-Marquardt on the banded-plus-arrow structure of a trajectory problem (README, Speed: the solver of the
// joint problems).
//
// Ceres's SPARSE_NORMAL_CHOLESKY forms J (2.2 M rows on the seed experiment) and J^T J cell by cell on one thread
// every iteration; that product was half of each iteration. Here each iteration is one pass over the records on
// every thread (information.h's ComputeNormalEquations: each record's J^T J by one product, into H_cc, H_cn and the
// band of H_nn, and g = J^T r; J is never stored), one factorisation of H + D and one pass of the costs alone at
// the trial point. The factorisation (LmLinear below): the banded arrow (the band by LAPACK's banded Cholesky, the
// calibration columns by their Schur complement; the seed experiment's 65 k band and 51 calibration columns), or,
// with many calibration columns (EuRoC's bias knots, each local in time), CHOLMOD on the whole matrix, its pattern
// analysed once per solve.
//
// The iteration is Ceres's Levenberg-Marquardt (TrustRegionMinimizer with LevenbergMarquardtStrategy, Jacobi
// scaling): solve (H + D) delta = -g with D = diag(clamp(s_i^2 H_ii, min_lm_diagonal, max_lm_diagonal) / s_i^2) /
// radius and s_i = 1 / (1 + sqrt(H_ii)); accept when the relative decrease rho = (cost change) / (model's cost
// change) exceeds min_relative_decrease, then radius /= max(1/3, 1 - (2 rho - 1)^3), else radius /= factor and
// factor *= 2; stop (CONVERGENCE) when |cost change| <= function_tolerance x cost, when |delta| <=
// parameter_tolerance x (|x| + parameter_tolerance), when max|g| <= gradient_tolerance or the radius falls below
// min_trust_region_radius; NO_CONVERGENCE after max_num_iterations; USER_FAILURE / USER_SUCCESS from a callback.
// A trial point where a residual cannot be evaluated or is not finite is rejected (its cost the largest double); a
// step where H + D does not factor or the model predicts no decrease is invalid (the radius shrinks alike); FAILURE
// after max_num_consecutive_invalid_steps invalid steps in a row. Cost = 1/2 r^T r, as Ceres's.
//
// Read from `options`: max_num_iterations, max_solver_time_in_seconds, num_threads, function_tolerance,
// gradient_tolerance, parameter_tolerance, initial_trust_region_radius, max_trust_region_radius,
// min_trust_region_radius, min_lm_diagonal, max_lm_diagonal, min_relative_decrease,
// max_num_consecutive_invalid_steps, callbacks. `summary` gets what ceres::Solve writes of: initial_cost,
// final_cost, termination_type, message, iterations (one IterationSummary per iteration, the stopping trial step not
// among them, as Ceres), num_successful_steps, num_unsuccessful_steps, the times (Jacobians = the passes with
// Jacobians and the accumulation of H, residuals = the passes of the costs alone, linear solver = the factorisation
// and solve), num_residual_blocks, num_residuals.
//
// The problem must be finalised, every residual block one of its records and every free parameter block in its block
// table (SolveError otherwise). At the end the parameter blocks hold the last accepted point, and the normal
// equations there are in the problem's information cache (under `information`'s options) for the passes after the
// solve.
#pragma once

#include <ceres/ceres.h>

#include "rigcal/problem/information.h"
#include "rigcal/problem/problem.h"

namespace rigcal {

// The linear solve: kAuto takes CHOLMOD on the whole matrix when its flops, estimated from how long each calibration
// column meets the trajectory, are under a quarter of the banded arrow's (many calibration columns local in time,
// as bias knots are), else the banded arrow (the two give the same step to rounding; tests/problem/lm_test.cc runs
// both).
enum class LmLinear { kAuto, kBandedArrow, kWhole };

void SolveBandedLm(const ceres::Solver::Options& options,
                   const InformationOptions& information,
                   Problem* problem,
                   ceres::Solver::Summary* summary,
                   LmLinear linear = LmLinear::kAuto);

}  // namespace rigcal
