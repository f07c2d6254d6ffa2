#include "rigcal/problem/lm.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "band_cholesky.h"
#include "whole_matrix.h"
#include "rigcal/core/error.h"
#include "rigcal/core/parallel.h"
#include "rigcal/core/progress.h"
#include "rigcal/residuals/manifolds.h"

namespace rigcal {

namespace {

// A free parameter block: where its tangent coordinates sit in the whole vector (calibration columns first, then
// the nuisance columns after them) and how a step moves it.
struct FreeBlock {
  double* data;
  int ambient;
  ManifoldKind manifold;
  int column;               // first column in [calibration | nuisance]
  std::vector<int> entries;  // free tangent entries, ascending
};

// (H + D) z = g by blocks, the trajectory's band first and the calibration columns as the arrow:
//   H_nn + D_n = L L^T (LAPACK's banded Cholesky, dpbtrf), W = L^-1 H_nc (band_cholesky.h, the columns split over the
//   threads), S = H_cc + D_c - W^T W (LLT), zc = S^-1 (gc - W^T L^-1 gn), zn = L^-T (L^-1 gn - W zc).
// n (w - 1)^2 + 2 n w nc + n nc^2 flops: the seed experiment's 65 k band columns and 51 calibration columns in
// about a tenth of CHOLMOD's time on the same matrix (which builds supernodes a band does not have).
class BandedArrow {
 public:
  BandedArrow(int nc, int nn, int width) : nc_(nc), nn_(nn), width_(width) {}

  // False when H + D is not positive definite.
  bool Solve(const NormalEquations& eq, const Eigen::VectorXd& d, const Eigen::VectorXd& g, int threads,
             Eigen::VectorXd* z) {
    Eigen::MatrixXd zn;
    if (nn_ > 0) {
      if (!band_.Factor(eq.band, d.data() + nc_, nn_, width_)) return false;
      eq.Hcn.DenseTransposeInto(&W_);
      if (!band_.Triangular(false, &W_, threads)) return false;  // W = L^-1 H_nc
      zn = g.tail(nn_);
      if (!band_.Triangular(false, &zn, 1)) return false;  // y = L^-1 gn
    }
    Eigen::VectorXd zc;
    if (nc_ > 0) {
      Eigen::MatrixXd S = eq.Hcc;
      S.diagonal() += d.head(nc_);
      if (nn_ > 0) S.selfadjointView<Eigen::Lower>().rankUpdate(W_.transpose(), -1.0);
      const Eigen::LLT<Eigen::MatrixXd> llt(S.selfadjointView<Eigen::Lower>());
      if (llt.info() != Eigen::Success) return false;
      Eigen::VectorXd rc = g.head(nc_);
      if (nn_ > 0) rc.noalias() -= W_.transpose() * zn;
      zc = llt.solve(rc);
      if (nn_ > 0) zn.noalias() -= W_ * zc;
    }
    if (nn_ > 0 && !band_.Triangular(true, &zn, 1)) return false;  // zn = L^-T (y - W zc)
    z->resize(nc_ + nn_);
    if (nc_ > 0) z->head(nc_) = zc;
    if (nn_ > 0) z->tail(nn_) = zn;
    *z = -*z;  // the step solves (H + D) delta = -g
    return z->allFinite();
  }

 private:
  int nc_, nn_, width_;
  BandCholesky band_;
  Eigen::MatrixXd W_;
};

// 1/2 r^T r over every record at the current values, on `threads` threads; false when a record cannot be
// evaluated or is not finite.
bool EvaluateCost(const Problem& p, int threads, double* cost) {
  const int n = std::max(1, threads);
  std::vector<double> part(n, 0.0);
  std::vector<char> ok(n, 1);
  RunOnThreads(n, [&](int t) {
    std::vector<double> res;
    const auto& recs = p.records();
    for (size_t ri = t; ri < recs.size() && ok[t]; ri += n) {
      res.resize(recs[ri].cost->num_residuals());
      if (!recs[ri].cost->Evaluate(recs[ri].params.data(), res.data(), nullptr)) {
        ok[t] = 0;
        break;
      }
      for (double v : res) part[t] += v * v;
    }
    if (!std::isfinite(part[t])) ok[t] = 0;
  });
  double s = 0;
  for (int t = 0; t < n; ++t) {
    if (!ok[t]) return false;
    s += part[t];
  }
  *cost = 0.5 * s;
  return true;
}

}  // namespace

void SolveBandedLm(const ceres::Solver::Options& so,
                   const InformationOptions& information,
                   Problem* problem,
                   ceres::Solver::Summary* summary,
                   LmLinear linear) {
  const double t_start = WallSeconds();
  *summary = ceres::Solver::Summary();
  Problem& p = *problem;
  const int nc = p.num_calibration(), nn = p.num_nuisance(), n = nc + nn;
  if (information.elimination != Elimination::kBanded) throw SolveError("lm: banded elimination only");
  if (p.ceres().NumResidualBlocks() != static_cast<int>(p.records().size()))
    throw SolveError("lm: a residual block of the problem is not among its records");
  // The free blocks, and every block Ceres would move among them.
  std::vector<FreeBlock> blocks;
  for (const ParamBlock& b : p.table().blocks()) {
    if (b.offset < 0) continue;
    blocks.push_back({b.data, b.ambient, b.manifold, b.role == BlockRole::kCalibration ? b.offset : nc + b.offset,
                      b.FreeEntries()});
  }
  {
    std::vector<double*> all;
    p.ceres().GetParameterBlocks(&all);
    for (double* d : all) {
      if (p.ceres().IsParameterBlockConstant(d)) continue;
      const ParamBlock* b = p.table().Find(d);
      if (!b || b->offset < 0) throw SolveError("lm: a free parameter block is not in the block table");
    }
  }
  long rows = 0;
  for (const ResidualRecord& r : p.records()) rows += r.cost->num_residuals();
  summary->num_residual_blocks = static_cast<int>(p.records().size());
  summary->num_residuals = static_cast<int>(rows);
  summary->num_parameters = n;
  summary->num_effective_parameters = n;
  summary->num_threads_used = std::max(1, so.num_threads);
  summary->linear_solver_type_used = ceres::SPARSE_NORMAL_CHOLESKY;
  summary->minimizer_type = ceres::TRUST_REGION;
  summary->trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;

  InformationOptions io = information;
  io.visit = nullptr;
  io.threads = std::max(1, so.num_threads);
  const int width = io.band;

  auto save = [&](std::vector<double>* x) {
    x->clear();
    for (const FreeBlock& b : blocks) x->insert(x->end(), b.data, b.data + b.ambient);
  };
  auto restore = [&](const std::vector<double>& x) {
    size_t k = 0;
    for (const FreeBlock& b : blocks) {
      std::copy(x.begin() + k, x.begin() + k + b.ambient, b.data);
      k += b.ambient;
    }
  };
  auto step = [&](const Eigen::VectorXd& delta) {
    for (const FreeBlock& b : blocks) {
      if (b.manifold == ManifoldKind::kQuaternion) {
        double q[4];
        LeftQuaternionManifold().Plus(b.data, delta.data() + b.column, q);
        std::copy(q, q + 4, b.data);
      } else {
        for (size_t k = 0; k < b.entries.size(); ++k) b.data[b.entries[k]] += delta[b.column + k];
      }
    }
  };
  auto timed = [](double* acc, auto&& fn) {
    const double t0 = WallSeconds();
    auto r = fn();
    *acc += WallSeconds() - t0;
    return r;
  };

  double jac_s = 0, res_s = 0, lin_s = 0;
  NormalEquations eq;
  std::vector<NormalEquations> spare;  // the other threads' sums, kept between passes
  auto normal = [&]() {
    ComputeNormalEquations(p, io, &eq, &spare);
    if (eq.m != rows || !std::isfinite(eq.chi2) || !eq.Hcc.allFinite() || !eq.gc.allFinite() || !eq.gn.allFinite())
      throw SolveError("lm: a residual could not be evaluated with its Jacobian at the current point");
    return true;
  };
  if (!TakeCachedNormalEquations(p, io, &eq) || eq.m != rows) timed(&jac_s, normal);
  double cost = 0.5 * eq.chi2;
  Eigen::VectorXd g(n);
  g << eq.gc, eq.gn;
  summary->initial_cost = cost;
  // Calibration columns that span the trajectory (the seed experiment's 51): the banded-plus-arrow factorisation;
  // many that are local in time (EuRoC's bias knots): the whole matrix by CHOLMOD in WholeMatrix's elimination order,
  // which keeps a local column local (WholeFactorIsCheaper). Simplicial CHOLMOD: the factor's supernodes are small (EuRoC
  // imu_april: 0.21 GFLOP a factorisation, 0.10 s, against the supernodal's 0.3 s, with a band of 48).
  std::unique_ptr<BandedArrow> arrow;
  std::unique_ptr<WholeFactor> whole;
  if (linear == LmLinear::kBandedArrow || (linear == LmLinear::kAuto && !WholeFactorIsCheaper(p, width)))
    arrow = std::make_unique<BandedArrow>(nc, nn, width);
  else
    whole = TakeWholeFactor(p, width, so.num_threads);
  struct ReturnOnExit {
    std::unique_ptr<WholeFactor>* f;
    ~ReturnOnExit() { ReturnWholeFactor(std::move(*f)); }
  } return_on_exit{&whole};
  double radius = so.initial_trust_region_radius, decrease = 2.0;
  int invalid_in_a_row = 0;
  std::vector<double> x_saved;
  // Ceres's LevenbergMarquardtStrategy after a rejected or an invalid step.
  const auto shrink = [&]() {
    radius /= decrease;
    decrease *= 2;
  };

  const auto finish = [&](ceres::TerminationType type, const std::string& message) {
    summary->termination_type = type;
    summary->message = message;
    summary->final_cost = cost;
    summary->jacobian_evaluation_time_in_seconds = jac_s;
    summary->residual_evaluation_time_in_seconds = res_s;
    summary->linear_solver_time_in_seconds = lin_s;
    summary->total_time_in_seconds = WallSeconds() - t_start;
    summary->minimizer_time_in_seconds = summary->total_time_in_seconds;
    CacheNormalEquations(p, io, std::move(eq));
  };
  // Appends the iteration, calls the callbacks; false (and the summary finished) when the minimiser stops there.
  const auto finalize = [&](ceres::IterationSummary it, double t_iter) {
    it.trust_region_radius = radius;
    it.gradient_max_norm = g.cwiseAbs().maxCoeff();
    it.gradient_norm = g.norm();
    it.iteration_time_in_seconds = WallSeconds() - t_iter;
    it.cumulative_time_in_seconds = WallSeconds() - t_start;
    if (it.iteration > 0) (it.step_is_successful ? summary->num_successful_steps : summary->num_unsuccessful_steps)++;
    summary->iterations.push_back(it);
    for (ceres::IterationCallback* cb : so.callbacks) {
      const ceres::CallbackReturnType r = (*cb)(it);
      if (r == ceres::SOLVER_ABORT) {
        finish(ceres::USER_FAILURE, "User callback returned SOLVER_ABORT.");
        return false;
      }
      if (r == ceres::SOLVER_TERMINATE_SUCCESSFULLY) {
        finish(ceres::USER_SUCCESS, "User callback returned SOLVER_TERMINATE_SUCCESSFULLY.");
        return false;
      }
    }
    char msg[200];
    if (summary->total_time_in_seconds = WallSeconds() - t_start;
        summary->total_time_in_seconds >= so.max_solver_time_in_seconds) {
      finish(ceres::NO_CONVERGENCE, "Maximum solver time reached.");
      return false;
    }
    if (it.iteration >= so.max_num_iterations) {
      std::snprintf(msg, sizeof msg, "Maximum number of iterations reached. Number of iterations: %d.", it.iteration);
      finish(ceres::NO_CONVERGENCE, msg);
      return false;
    }
    if (it.gradient_max_norm <= so.gradient_tolerance) {
      std::snprintf(msg, sizeof msg, "Gradient tolerance reached. Gradient max norm: %e <= %e", it.gradient_max_norm,
                    so.gradient_tolerance);
      finish(ceres::CONVERGENCE, msg);
      return false;
    }
    if (radius < so.min_trust_region_radius) {
      std::snprintf(msg, sizeof msg, "Minimum trust region radius reached. Trust region radius: %e <= %e", radius,
                    so.min_trust_region_radius);
      finish(ceres::CONVERGENCE, msg);
      return false;
    }
    return true;
  };

  ceres::IterationSummary it0;
  it0.iteration = 0;
  it0.cost = cost;
  it0.step_is_valid = it0.step_is_successful = true;  // as Ceres reports the start
  if (!finalize(it0, t_start)) return;
  for (int iteration = 1;; ++iteration) {
    const double t_iter = WallSeconds();
    ceres::IterationSummary it;
    it.iteration = iteration;
    it.cost = cost;
    // Levenberg-Marquardt's diagonal in Ceres's Jacobi-scaled variables, back in the unscaled ones.
    Eigen::VectorXd d(n);
    for (int i = 0; i < n; ++i) {
      const double h = i < nc ? eq.Hcc(i, i) : eq.band[static_cast<size_t>(i - nc) * width];
      const double s = 1.0 / (1.0 + std::sqrt(std::max(0.0, h)));
      d[i] = std::clamp(h * s * s, so.min_lm_diagonal, so.max_lm_diagonal) / (s * s) / radius;
    }
    Eigen::VectorXd delta;
    bool valid = timed(&lin_s, [&]() {
      if (arrow) return arrow->Solve(eq, d, g, so.num_threads, &delta);
      if (!whole->Factorize(eq, d)) return false;
      Eigen::MatrixXd z;
      if (!whole->Solve(g, &z)) return false;
      delta = -z.col(0);
      return delta.allFinite();
    });
    double candidate = 0, model_change = 0;
    if (valid) {
      it.step_norm = delta.norm();
      model_change = -0.5 * g.dot(delta) + 0.5 * delta.dot(d.cwiseProduct(delta));
      valid = model_change > 0;  // Ceres: a step the model says does not decrease the cost is invalid
    }
    if (valid) {
      save(&x_saved);
      step(delta);
      // A trial point where a residual cannot be evaluated (or is not finite) costs the largest double, as in
      // Ceres: the step is valid and rejected.
      if (!timed(&res_s, [&]() { return EvaluateCost(p, so.num_threads, &candidate); }))
        candidate = std::numeric_limits<double>::max();
    }
    it.step_is_valid = valid;
    if (!valid) {
      // Ceres's HandleInvalidStep (the linear solve failed or the model does not decrease): the radius shrinks as
      // after a rejected step.
      if (++invalid_in_a_row >= so.max_num_consecutive_invalid_steps) {
        char msg[160];
        std::snprintf(msg, sizeof msg, "Number of consecutive invalid steps more than %d",
                      so.max_num_consecutive_invalid_steps);
        finish(ceres::FAILURE, msg);
        return;
      }
      shrink();
      it.step_is_successful = false;
      if (!finalize(it, t_iter)) return;
      continue;
    }
    invalid_in_a_row = 0;
    it.cost_change = cost - candidate;
    it.relative_decrease = it.cost_change / model_change;
    // The stopping tests on the trial step, before it is accepted (as Ceres: the point stays where it was).
    double xnorm2 = 0;
    for (double v : x_saved) xnorm2 += v * v;
    const double xnorm = std::sqrt(xnorm2);
    char msg[200];
    if (it.step_norm <= so.parameter_tolerance * (xnorm + so.parameter_tolerance)) {
      restore(x_saved);
      std::snprintf(msg, sizeof msg, "Parameter tolerance reached. Relative step_norm: %e <= %e.",
                    it.step_norm / (xnorm + so.parameter_tolerance), so.parameter_tolerance);
      finish(ceres::CONVERGENCE, msg);
      return;
    }
    if (std::abs(it.cost_change) <= so.function_tolerance * cost) {
      restore(x_saved);
      std::snprintf(msg, sizeof msg, "Function tolerance reached. |cost_change|/cost: %e <= %e",
                    std::abs(it.cost_change) / cost, so.function_tolerance);
      finish(ceres::CONVERGENCE, msg);
      return;
    }
    if (it.relative_decrease > so.min_relative_decrease) {
      it.step_is_successful = true;
      cost = candidate;
      it.cost = cost;
      radius = std::min(so.max_trust_region_radius,
                        radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * it.relative_decrease - 1.0, 3)));
      decrease = 2.0;
      timed(&jac_s, normal);
      g << eq.gc, eq.gn;
    } else {
      restore(x_saved);
      it.step_is_successful = false;
      shrink();
    }
    if (!finalize(it, t_iter)) return;
  }
}

}  // namespace rigcal
