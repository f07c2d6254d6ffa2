#include "rigcal/problem/lm.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "band_cholesky.h"
#include "parallel.h"
#include "rigcal/core/error.h"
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

// H + D for CHOLMOD: the pattern fixed once per structure from which blocks share a record (the whole H_cc, H_cn's
// entries whose blocks meet in a record, the band of H_nn), the values filled from the normal equations at each trial
// radius. Stored as the upper triangle in an elimination order of its own, which CHOLMOD takes as it is (natural
// ordering): the nuisance columns in their (time) order, and each calibration column right after the last nuisance
// column it meets (a calibration column meeting none, or the last one, at the end). A bias knot's columns, which meet
// about a second of the trajectory, are then eliminated as soon as that second is, and the factor's columns keep the
// band, the few bias knots alive at that time and the global columns: EuRoC imu_april's 43 k band and 447
// calibration columns in a seventh of the flops of CHOLMOD's AMD ordering. The upper triangle is what CHOLMOD's
// simplicial factorisation reads (the lower one it transposes at every factorisation).
class WholeMatrix {
 public:
  WholeMatrix(const Problem& p, int width) : nc_(p.num_calibration()), nn_(p.num_nuisance()), width_(width) {
    const int n = nc_ + nn_;
    // Which nuisance columns each calibration column meets, and which calibration columns (the lower triangle).
    std::vector<std::vector<char>> meets(nc_, std::vector<char>(nn_, 0)), meets_cc(nc_, std::vector<char>(nc_, 0));
    for (const ResidualRecord& r : p.records()) {
      std::vector<std::pair<int, int>> cal, nui;  // (first column, free size)
      for (size_t k = 0; k < r.params.size(); ++k) {
        const ParamBlock* b = r.block(k, p.table());
        if (!b || b->offset < 0) continue;
        (b->role == BlockRole::kCalibration ? cal : nui).push_back({b->offset, b->free});
      }
      for (const auto& [c0, cs] : cal) {
        for (const auto& [n0, ns] : nui)
          for (int c = c0; c < c0 + cs; ++c) std::fill(meets[c].begin() + n0, meets[c].begin() + n0 + ns, 1);
        for (const auto& [d0, ds] : cal)
          for (int c = c0; c < c0 + cs; ++c)
            for (int d = std::max(d0, c); d < d0 + ds; ++d) meets_cc[c][d] = 1;
      }
    }
    // The elimination order: order_[J] is the column (calibration 0..nc-1, nuisance nc + r) at position J.
    std::vector<std::vector<int>> after(nn_ + 1);  // calibration columns placed after nuisance column r (nn: the end)
    for (int c = 0; c < nc_; ++c) {
      int last = -1;
      for (int r = nn_ - 1; r >= 0 && last < 0; --r)
        if (meets[c][r]) last = r;
      after[last < 0 || last == nn_ - 1 ? nn_ : last].push_back(c);
    }
    order_.reserve(n);
    for (int r = 0; r <= nn_; ++r) {
      if (r < nn_) order_.push_back(nc_ + r);
      for (int c : after[r]) order_.push_back(c);
    }
    position_.assign(n, 0);
    for (int J = 0; J < n; ++J) position_[order_[J]] = J;
    // The entries of the original lower triangle, each with where its value comes from.
    std::vector<Entry> entries;
    for (int j = 0; j < nc_; ++j) {
      for (int i = j; i < nc_; ++i)
        if (i == j || meets_cc[j][i]) entries.push_back(Make(i, j, 0, i + static_cast<long>(j) * nc_));
      for (int r = 0; r < nn_; ++r)
        if (meets[j][r]) entries.push_back(Make(nc_ + r, j, 1, j + static_cast<long>(r) * nc_));
    }
    for (int c = 0; c < nn_; ++c)
      for (int off = 0; off < width_ && c + off < nn_; ++off)
        entries.push_back(Make(nc_ + c + off, nc_ + c, 2, static_cast<long>(c) * width_ + off));
    std::sort(entries.begin(), entries.end(),
              [](const Entry& a, const Entry& b) { return a.col != b.col ? a.col < b.col : a.row < b.row; });
    outer_.assign(n + 1, 0);
    inner_.resize(entries.size());
    diagonal_.assign(n, -1);
    for (size_t k = 0; k < entries.size(); ++k) {
      const Entry& e = entries[k];
      inner_[k] = e.row;
      outer_[e.col + 1] = static_cast<int>(k + 1);
      if (e.row == e.col) diagonal_[order_[e.col]] = static_cast<int>(k);
      sources_[e.source].push_back({static_cast<int>(k), e.index});
    }
    for (int J = 0; J < n; ++J) outer_[J + 1] = std::max(outer_[J + 1], outer_[J]);
    values_.assign(inner_.size(), 0.0);
  }

  // The values of H + diag(d) (d over all n columns, in the original order).
  void Fill(const NormalEquations& eq, const Eigen::VectorXd& d) {
    const double* from[3] = {eq.Hcc.data(), eq.Hcn.data(), eq.band.data()};
    for (int s = 0; s < 3; ++s)
      for (const auto& [k, index] : sources_[s]) values_[k] = from[s][index];
    for (int i = 0; i < nc_ + nn_; ++i) values_[diagonal_[i]] += d[i];
  }

  Eigen::Map<const Eigen::SparseMatrix<double>> View() const {
    const int n = nc_ + nn_;
    return Eigen::Map<const Eigen::SparseMatrix<double>>(n, n, static_cast<int>(values_.size()), outer_.data(),
                                                         inner_.data(), values_.data());
  }

  // A vector in the original column order to the elimination order, and back.
  Eigen::VectorXd ToOrder(const Eigen::VectorXd& v) const {
    Eigen::VectorXd out(v.size());
    for (size_t J = 0; J < order_.size(); ++J) out[J] = v[order_[J]];
    return out;
  }
  Eigen::VectorXd FromOrder(const Eigen::VectorXd& v) const {
    Eigen::VectorXd out(v.size());
    for (size_t J = 0; J < order_.size(); ++J) out[order_[J]] = v[J];
    return out;
  }

 private:
  struct Entry {
    int row, col;  // positions in the elimination order, row <= col
    int source;    // 0: Hcc, 1: Hcn, 2: band
    long index;    // into that source's storage
  };
  // Entry (i, j), i >= j in the original order: the upper triangle of the elimination order holds it at (min, max).
  Entry Make(int i, int j, int source, long index) const {
    const int a = position_[i], b = position_[j];
    return {std::min(a, b), std::max(a, b), source, index};
  }

  int nc_, nn_, width_;
  std::vector<int> order_, position_;
  std::vector<int> outer_, inner_, diagonal_;
  std::vector<std::pair<int, long>> sources_[3];
  std::vector<double> values_;
};

// The structure WholeMatrix's pattern follows from: the sizes, and for each record its free blocks' columns.
std::vector<int> StructureKey(const Problem& p, int width) {
  std::vector<int> key = {p.num_calibration(), p.num_nuisance(), width};
  for (const ResidualRecord& r : p.records()) {
    key.push_back(-1);
    for (size_t k = 0; k < r.params.size(); ++k) {
      const ParamBlock* b = r.block(k, p.table());
      if (!b || b->offset < 0) continue;
      key.push_back(b->role == BlockRole::kCalibration ? b->offset : -2 - b->offset);
      key.push_back(b->free);
    }
  }
  return key;
}

// The whole matrix with CHOLMOD's symbolic factorisation (the ordering and the elimination tree), kept between the
// solves of problems of one structure: the variance components' and the time-correlation check's re-solves rebuild
// the problem with the same blocks and records (EuRoC camera_imu: the pattern 0.15 s and the analysis 0.37 s of
// each of its five solves). Entries are taken out while a solve uses them (concurrent solves of montecarlo each
// have their own).
struct WholeFactor {
  std::vector<int> key;
  std::unique_ptr<WholeMatrix> matrix;
  Eigen::CholmodSimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Upper> chol;
  bool analysed = false;
};

std::mutex g_whole_mutex;
std::vector<std::unique_ptr<WholeFactor>> g_whole_free;  // at most kKeptWholeFactors, the latest last
constexpr size_t kKeptWholeFactors = 2;

std::unique_ptr<WholeFactor> TakeWholeFactor(const Problem& p, int width) {
  std::vector<int> key = StructureKey(p, width);
  {
    std::lock_guard<std::mutex> lock(g_whole_mutex);
    for (auto it = g_whole_free.begin(); it != g_whole_free.end(); ++it)
      if ((*it)->key == key) {
        std::unique_ptr<WholeFactor> f = std::move(*it);
        g_whole_free.erase(it);
        return f;
      }
  }
  auto f = std::make_unique<WholeFactor>();
  f->key = std::move(key);
  f->matrix = std::make_unique<WholeMatrix>(p, width);
  return f;
}

void ReturnWholeFactor(std::unique_ptr<WholeFactor> f) {
  if (!f) return;
  std::lock_guard<std::mutex> lock(g_whole_mutex);
  g_whole_free.push_back(std::move(f));
  if (g_whole_free.size() > kKeptWholeFactors) g_whole_free.erase(g_whole_free.begin());
}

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
      std::vector<double> ab = eq.band;
      for (int c = 0; c < nn_; ++c) ab[static_cast<size_t>(c) * width_] += d[nc_ + c];
      if (!band_.Factor(std::move(ab), nn_, width_)) return false;
      W_ = eq.Hcn.transpose();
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
    whole = TakeWholeFactor(p, width);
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
      whole->matrix->Fill(eq, d);
      const auto H = whole->matrix->View();
      if (!whole->analysed) {
        // The matrix's own elimination order (WholeMatrix), unpermuted: no postordering, and the upper triangle
        // factorised as it is stored (no transpose at each factorisation).
        whole->chol.cholmod().nmethods = 1;
        whole->chol.cholmod().method[0].ordering = CHOLMOD_NATURAL;
        whole->chol.cholmod().postorder = 0;
        whole->chol.analyzePattern(H);
        whole->analysed = true;
      }
      whole->chol.factorize(H);
      if (whole->chol.info() != Eigen::Success) return false;
      delta = -whole->matrix->FromOrder(whole->chol.solve(whole->matrix->ToOrder(g)));
      return whole->chol.info() == Eigen::Success && delta.allFinite();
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
