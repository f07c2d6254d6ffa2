// Monte Carlo consistency of the joint solver's uncertainty (issue 5).
//
// For seeds S .. S+N-1 the experiment is re-simulated with the same truth (only SimConfig::seed changes), solved
// (SolveJoint, quiet, one Ceres thread per solve, `jobs` solves at once), and the errors are compared with the
// reported sigmas and covariance:
//   error e = truth - estimate per scalar; rotations (names ending rx, ry, rz) as the component of
//             phi = Log(R_true R_est^T) (RotationErrorLeft, the full-angle left perturbation of result.yaml);
//   per scalar over the successful runs: mean_error, rms_error = sqrt(mean e^2), mean_sigma,
//             ratio = rms_error / mean_sigma (1 when the sigmas are right), coverK = fraction of runs with
//             |e| <= K sigma_run (Gaussian: 0.683, 0.954, 0.997);
//   NEES per run = e^T C^-1 e over the estimated scalars with a truth (gravity.z dropped: gravity has 2 dof),
//             C the run's covariance block; with consistent covariances sum_i NEES_i ~ chi2(sum_i dim_i), so the
//             95 % interval of the mean NEES over N runs is [chi2inv(0.025, D) / N, chi2inv(0.975, D) / N],
//             D = sum_i dim_i (= N dim).
// Everything in SI units (m, rad, s, px, 1).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "rigcal/io/result.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {

// Regularised lower incomplete gamma function P(a, x) = gamma(a, x) / Gamma(a), a > 0, x >= 0
// (series for x < a + 1, Lentz continued fraction for Q = 1 - P otherwise).
double RegularizedGammaP(double a, double x);

// Quantile of the chi-square distribution with k > 0 degrees of freedom: x with P(k/2, x/2) = p, 0 < p < 1.
// Wilson-Hilferty start x0 = k (1 - 2/(9k) + z sqrt(2/(9k)))^3 (z the normal quantile), then Newton steps
// x <- x - (P(k/2, x/2) - p) / f(x) with the density f(x) = x^(k/2-1) e^(-x/2) / (2^(k/2) Gamma(k/2)).
double ChiSquareQuantile(double p, double k);

// Quantile of the standard normal distribution (Acklam's rational approximation refined by one Halley step on
// erfc), 0 < p < 1.
double NormalQuantile(double p);

// Errors truth - estimate of every estimate with a sigma and a truth value (rotations as above).
std::map<std::string, double> EstimateErrors(const Result& result, const std::vector<TruthValue>& truth);

// NEES of the errors over the covariance block of the scalars in `errors` (gravity.z dropped); *dim its size.
double ComputeNees(const Result& result, const std::map<std::string, double>& errors, int* dim);

struct MonteCarloOptions {
  int runs = 50;
  uint64_t first_seed = 1;
  int jobs = 1;                // solves at once (each with JointConfig::threads = 1)
  bool quiet = false;          // no progress bar
  bool keep_results = false;   // keep each run's Result in MonteCarloRun::result
};

struct MonteCarloRun {
  uint64_t seed = 0;
  bool ok = false;
  std::string failure;                    // SolveError message when !ok
  std::map<std::string, double> errors;   // truth - estimate (SI)
  std::map<std::string, double> sigmas;   // reported sigma (SI)
  double nees = 0.0;
  int dim = 0;
  double seconds = 0.0;                   // wall time of simulate + solve
  Result result;                          // only with keep_results
};

struct ParameterStats {
  std::string name;
  std::string unit;
  int runs = 0;
  double mean_error = 0.0;
  double rms_error = 0.0;
  double mean_sigma = 0.0;
  double ratio = 0.0;          // rms_error / mean_sigma
  double cover[3] = {0, 0, 0};  // cover1, cover2, cover3
};

struct MonteCarloSummary {
  std::vector<MonteCarloRun> runs;  // in seed order
  std::vector<ParameterStats> parameters;
  int failed = 0;
  double mean_nees = 0.0;
  long total_dim = 0;          // D = sum of the successful runs' dims
  double nees_lower = 0.0;     // chi2inv(0.025, D) / N_ok
  double nees_upper = 0.0;     // chi2inv(0.975, D) / N_ok
};

// Simulates and solves the runs (thread pool over seeds) and computes the statistics. A run that throws
// SolveError is counted as failed; InputError propagates. Throws SolveError when no run succeeded.
MonteCarloSummary RunMonteCarlo(const SimConfig& sim, const JointConfig& joint, const MonteCarloOptions& options);

// Acceptance of issue 5 per group (camera, T_tool_cam, T_base_target, T_cam_imu translation = lever arm,
// T_cam_imu rotation, clock, ...): every member with ratio in [0.8, 1.25] and cover3 >= 0.97.
struct GroupVerdict {
  std::string group;
  bool pass = true;
  std::string detail;  // worst ratio / coverage and the failing members
};
std::vector<GroupVerdict> Verdicts(const MonteCarloSummary& summary);
std::string ParameterGroup(const std::string& name);

// montecarlo.csv: name,runs,mean_error,rms_error,mean_sigma,ratio,cover1,cover2,cover3 (SI units).
std::string MonteCarloCsv(const MonteCarloSummary& summary);
// nees.csv: seed,nees,dim (successful runs).
std::string NeesCsv(const MonteCarloSummary& summary);
// nees_summary.csv: runs,failed,total_dim,mean_nees,lower_95,upper_95,inside.
std::string NeesSummaryCsv(const MonteCarloSummary& summary);

}  // namespace rigcal
