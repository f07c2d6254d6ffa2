#include "rigcal/problem/information.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "band_cholesky.h"
#include "whole_matrix.h"
#include "rigcal/core/error.h"
#include "rigcal/core/memory.h"
#include "rigcal/core/parallel.h"

namespace rigcal {

// The tangent Jacobian of one block into *out: ja x PlusJacobian(x) for a quaternion, ja for a vector, then the
// columns `free` (nullptr: every column, without the selection's copy).
void TangentInto(const double* x,
                 const double* ja,
                 int m,
                 int ambient,
                 ManifoldKind manifold,
                 const std::vector<int>* free,
                 Eigen::MatrixXd* out) {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const RowMajor> Ja(ja, m, ambient);
  Eigen::MatrixXd all;
  Eigen::MatrixXd* full = free ? &all : out;
  if (manifold == ManifoldKind::kQuaternion) {
    Eigen::Matrix<double, 4, 3, Eigen::RowMajor> P;
    LeftQuaternionManifold().PlusJacobian(x, P.data());
    full->resize(m, 3);
    full->noalias() = Ja * P;
  } else {
    *full = Ja;
  }
  if (!free) return;
  out->resize(m, static_cast<Eigen::Index>(free->size()));
  for (size_t k = 0; k < free->size(); ++k) out->col(k) = all.col((*free)[k]);
}

Eigen::MatrixXd TangentJacobian(
    const double* x, const double* ja, int m, int ambient, ManifoldKind manifold, const std::vector<int>& free) {
  Eigen::MatrixXd out;
  TangentInto(x, ja, m, ambient, manifold, &free, &out);
  return out;
}

namespace {

using Accumulator = NormalEquations;

int BandWidth(const InformationOptions& o) {
  return o.elimination == Elimination::kBanded ? o.band : o.elimination == Elimination::kBlockDiagonal ? o.block : 0;
}

// A thread's reusable buffers for RecordTangents and AddRecord (a record evaluation allocates nothing once they have
// grown to the largest record).
struct RecordScratch {
  std::vector<double> jac;
  std::vector<double*> ptrs;
  Eigen::MatrixXd J, Jt, G;  // AddRows: the rows' tangent Jacobian, all blocks side by side, its transpose, J^T J
  Eigen::VectorXd g;
  std::vector<int> order, at;  // AddRows: the blocks in J's order, and each one's first column in J
  std::vector<int> active;     // AddRecord: the blocks of one run of rows
};

// The tangent Jacobians of one record: (column, m x free) for calibration blocks (column >= 0) and nuisance
// blocks (encoded as -(column + 1)); constant blocks are left out. False when Ceres cannot evaluate it.
bool RecordTangents(const BlockTable& table,
                    const ResidualRecord& r,
                    std::vector<double>* res,
                    std::vector<std::pair<int, Eigen::MatrixXd>>* tj,
                    RecordScratch* s) {
  const int m = r.cost->num_residuals();
  res->resize(m);
  const auto& sizes = r.cost->parameter_block_sizes();
  size_t total = 0;
  for (int sz : sizes) total += static_cast<size_t>(m) * sz;
  if (s->jac.size() < total) s->jac.resize(total);
  s->ptrs.resize(sizes.size());
  total = 0;
  for (size_t b = 0; b < sizes.size(); ++b) {
    s->ptrs[b] = s->jac.data() + total;
    total += static_cast<size_t>(m) * sizes[b];
  }
  if (!r.cost->Evaluate(r.params.data(), res->data(), s->ptrs.data())) return false;
  size_t k = 0;
  for (size_t b = 0; b < sizes.size(); ++b) {
    const ParamBlock* blk = r.block(b, table);
    if (!blk || blk->offset < 0) continue;
    if (tj->size() <= k) tj->resize(k + 1);
    auto& slot = (*tj)[k++];
    slot.first = blk->role == BlockRole::kCalibration ? blk->offset : -(blk->offset + 1);
    if (blk->fixed.empty()) {
      TangentInto(r.params[b], s->ptrs[b], m, sizes[b], blk->manifold, nullptr, &slot.second);
    } else {
      const std::vector<int> free = blk->FreeEntries();
      TangentInto(r.params[b], s->ptrs[b], m, sizes[b], blk->manifold, &free, &slot.second);
    }
  }
  tj->resize(k);
  return true;
}

// Adds the rows [r0, r0 + nr) of one record over its blocks `active` (on those rows every other block is zero):
// their Jacobians side by side as one nr x K matrix J, the calibration blocks first and the nuisance blocks after
// them in column order, G = J^T J by one product, then G block by block to its place: H_cc (both triangles) and
// H_cn by block additions, the nuisance part into the band, one contiguous addition per column (of the whole
// nuisance range when the blocks' columns are contiguous, as a spline's four knots are, else of each block).
// H_cc and g_c go to *a, H_cn, the band and g_n to *nu (the same accumulator, or the one the threads share).
void AddRows(const std::vector<std::pair<int, Eigen::MatrixXd>>& tj,
             const std::vector<double>& res,
             const std::vector<int>& active,
             int r0,
             int nr,
             int width,
             Accumulator* a,
             Accumulator* nu,
             RecordScratch* s) {
  // Order: calibration blocks, then nuisance blocks by column.
  s->order.clear();
  for (int b : active)
    if (tj[b].first >= 0) s->order.push_back(b);
  const size_t n_cal = s->order.size();
  for (int b : active)
    if (tj[b].first < 0) s->order.push_back(b);
  std::sort(s->order.begin() + n_cal, s->order.end(),
            [&](int x, int y) { return -tj[x].first < -tj[y].first; });
  int K = 0;
  for (int b : active) K += static_cast<int>(tj[b].second.cols());
  // A few rows: J^T (K x nr), whose columns are J's rows; more: J.
  const bool few = nr <= 8;
  if (few)
    s->Jt.resize(K, nr);
  else
    s->J.resize(nr, K);
  s->at.resize(s->order.size());
  int at = 0, Kc = 0;
  bool contiguous = true;
  int next_n = -1;
  for (size_t k = 0; k < s->order.size(); ++k) {
    const auto& [c, Jb] = tj[s->order[k]];
    if (few)
      s->Jt.middleRows(at, Jb.cols()) = Jb.middleRows(r0, nr).transpose();
    else
      s->J.middleCols(at, Jb.cols()) = Jb.middleRows(r0, nr);
    s->at[k] = at;
    if (c >= 0) {
      Kc += static_cast<int>(Jb.cols());
    } else {
      if (next_n >= 0 && -c - 1 != next_n) contiguous = false;
      next_n = -c - 1 + static_cast<int>(Jb.cols());
    }
    at += static_cast<int>(Jb.cols());
  }
  // The lower triangle of G = J^T J: for a few rows by rank-one updates of its columns (Eigen's general product
  // costs more than the arithmetic there), else by the general product.
  s->G.resize(K, K);
  const Eigen::Map<const Eigen::VectorXd> rr(res.data() + r0, nr);
  if (few) {
    s->g.noalias() = rr[0] * s->Jt.col(0);
    for (int r = 1; r < nr; ++r) s->g.noalias() += rr[r] * s->Jt.col(r);
    for (int r = 0; r < nr; ++r) {
      const double* u = s->Jt.col(r).data();
      for (int j = 0; j < K; ++j) {
        auto col = s->G.col(j).segment(j, K - j);
        const Eigen::Map<const Eigen::VectorXd> uj(u + j, K - j);
        if (r == 0)
          col.noalias() = u[j] * uj;
        else
          col.noalias() += u[j] * uj;
      }
    }
  } else {
    s->G.setZero();
    s->G.selfadjointView<Eigen::Lower>().rankUpdate(s->J.transpose());
    s->g.noalias() = s->J.transpose() * rr;
  }
  const int Kn = K - Kc;
  // Only G's lower triangle is read: blocks above the diagonal as the transposes of their mirror images.
  for (size_t x = 0; x < n_cal; ++x) {
    const auto& [cx, Jx] = tj[s->order[x]];
    const int ax = s->at[x], kx = static_cast<int>(Jx.cols());
    a->gc.segment(cx, kx) += s->g.segment(ax, kx);
    for (size_t y = 0; y < n_cal; ++y) {
      const auto& [cy, Jy] = tj[s->order[y]];
      const int ay = s->at[y], ky = static_cast<int>(Jy.cols());
      if (y < x)
        a->Hcc.block(cx, cy, kx, ky) += s->G.block(ax, ay, kx, ky);
      else if (y > x)
        a->Hcc.block(cx, cy, kx, ky) += s->G.block(ay, ax, ky, kx).transpose();
      else
        a->Hcc.block(cx, cy, kx, kx) += s->G.block(ax, ax, kx, kx).selfadjointView<Eigen::Lower>();
    }
    // H_cn's rows of block x over the nuisance blocks (each row contiguous, as G's columns).
    for (size_t y = n_cal; y < s->order.size(); ++y) {
      const auto& [cy, Jy] = tj[s->order[y]];
      const int ky = static_cast<int>(Jy.cols()), ay = s->at[y];
      for (int i = 0; i < kx; ++i) {
        double* row = nu->Hcn.data() + nu->Hcn.index(cx + i, -cy - 1);
        const double* from = s->G.col(ax + i).data() + ay;
        for (int j = 0; j < ky; ++j) row[j] += from[j];
      }
    }
  }
  if (Kn == 0) return;
  const int n0 = -tj[s->order[n_cal]].first - 1;
  if (contiguous) {
    if (Kn > width) throw SolveError("information: a residual spans nuisance columns beyond the band");
    nu->gn.segment(n0, Kn) += s->g.tail(Kn);
    for (int col = 0; col < Kn; ++col)
      Eigen::Map<Eigen::VectorXd>(nu->band.data() + static_cast<size_t>(n0 + col) * width, Kn - col) +=
          s->G.col(Kc + col).segment(Kc + col, Kn - col);
    return;
  }
  // Blocks in column order: block x's rows below (or on) block y's columns, one contiguous addition per column.
  for (size_t x = n_cal; x < s->order.size(); ++x) {
    const auto& [cx, Jx] = tj[s->order[x]];
    const int rx = -cx - 1, ax = s->at[x], kx = static_cast<int>(Jx.cols());
    nu->gn.segment(rx, kx) += s->g.segment(ax, kx);
    for (size_t y = n_cal; y <= x; ++y) {
      const auto& [cy, Jy] = tj[s->order[y]];
      const int ry = -cy - 1, ay = s->at[y];
      for (int j = 0; j < Jy.cols(); ++j) {
        const int col = ry + j;
        const int i0 = std::max(0, col - rx);  // rows at or below the diagonal
        if (i0 >= kx) continue;
        if (rx + kx - 1 - col >= width) throw SolveError("information: a residual spans nuisance columns beyond the band");
        Eigen::Map<Eigen::VectorXd>(nu->band.data() + static_cast<size_t>(col) * width + (rx + i0 - col), kx - i0) +=
            s->G.col(ay + j).segment(ax + i0, kx - i0);
      }
    }
  }
}

// Adds one record's J^T J and J^T r. When its rows fall into a few runs over which different blocks are zero (an
// IMU sample: the gyro triad is zero in the positions, the lever arm, the accelerometer's model and gravity; the
// accelerometer triad in the gyro's model), each run is added over its own blocks only, which skips the products
// of blocks that share no row; otherwise the whole record at once.
void AddRecord(const std::vector<std::pair<int, Eigen::MatrixXd>>& tj,
               const std::vector<double>& res,
               int width,
               Accumulator* a,
               Accumulator* nu,
               RecordScratch* s) {
  if (tj.empty()) return;
  const int m = static_cast<int>(res.size());
  const int nb = static_cast<int>(tj.size());
  if (m <= 64 && nb <= 64) {
    // Each row's set of blocks with a nonzero entry, and the runs of equal sets (at most 4 are worth splitting).
    uint64_t sig[64] = {0};
    for (int b = 0; b < nb; ++b) {
      const Eigen::MatrixXd& Jb = tj[b].second;
      for (int c = 0; c < Jb.cols(); ++c)
        for (int r = 0; r < m; ++r)
          if (Jb(r, c) != 0.0) sig[r] |= uint64_t{1} << b;
    }
    constexpr int kMaxRuns = 4;
    int start[kMaxRuns + 1], runs = 0;
    for (int r = 0; r < m; ++r)
      if (r == 0 || sig[r] != sig[r - 1]) {
        if (runs == kMaxRuns) {  // too many: the whole record at once
          runs = 0;
          break;
        }
        start[runs++] = r;
      }
    if (runs > 1) {
      start[runs] = m;
      int K = 0;
      for (const auto& b : tj) K += static_cast<int>(b.second.cols());
      const long whole = static_cast<long>(m) * K * K;
      long split = 0;
      for (int k = 0; k < runs; ++k) {
        int Kr = 0;
        for (int b = 0; b < nb; ++b)
          if (sig[start[k]] >> b & 1) Kr += static_cast<int>(tj[b].second.cols());
        split += static_cast<long>(start[k + 1] - start[k]) * Kr * Kr;
      }
      if (10 * split < 7 * whole) {
        for (int k = 0; k < runs; ++k) {
          s->active.clear();
          for (int b = 0; b < nb; ++b)
            if (sig[start[k]] >> b & 1) s->active.push_back(b);
          if (!s->active.empty()) AddRows(tj, res, s->active, start[k], start[k + 1] - start[k], width, a, nu, s);
        }
        return;
      }
    }
  }
  s->active.resize(nb);
  for (int b = 0; b < nb; ++b) s->active[b] = b;
  AddRows(tj, res, s->active, 0, m, width, a, nu, s);
}

RecordJacobian MakeRecordJacobian(int index,
                                  const std::vector<double>& res,
                                  const std::vector<std::pair<int, Eigen::MatrixXd>>& tj) {
  RecordJacobian rj;
  rj.record = index;
  rj.res = Eigen::Map<const Eigen::VectorXd>(res.data(), res.size());
  for (const auto& [col, J] : tj) {
    if (col >= 0)
      rj.jcb.push_back({col, J});
    else
      rj.jn.push_back({-col - 1, J});
  }
  return rj;
}

using RecordFn =
    std::function<void(int, int, const std::vector<double>&, const std::vector<std::pair<int, Eigen::MatrixXd>>&)>;

// One pass over the records, thread t taking lists[t] in its order: fn(t, record index, residuals, tangent
// Jacobians) for every record Ceres can evaluate; the others left out or a SolveError (throw_on_fail). begin(t),
// when given, runs first on each thread.
void ForEachRecordIn(const Problem& p, const std::vector<std::vector<int>>& lists, bool throw_on_fail,
                     const RecordFn& fn, const std::function<void(int)>& begin = nullptr) {
  RunOnThreads(static_cast<int>(lists.size()), [&](int t) {
    if (begin) begin(t);
    std::vector<double> res;
    std::vector<std::pair<int, Eigen::MatrixXd>> tj;
    RecordScratch scratch;
    const auto& recs = p.records();
    for (int ri : lists[t]) {
      if (!RecordTangents(p.table(), recs[ri], &res, &tj, &scratch)) {
        if (throw_on_fail)
          throw SolveError("covariance: a residual could not be evaluated (a corner behind the camera?)");
        continue;
      }
      fn(t, ri, res, tj);
    }
  });
}

// ... on `threads` threads, records tid, tid + n, ... (begin(t), when given, first on each thread).
void ForEachRecord(const Problem& p, int threads, bool throw_on_fail, const RecordFn& fn) {
  const int n = std::max(1, threads);
  std::vector<std::vector<int>> lists(n);
  for (size_t ri = 0; ri < p.records().size(); ++ri) lists[ri % n].push_back(static_cast<int>(ri));
  ForEachRecordIn(p, lists, throw_on_fail, fn);
}

// Sets an accumulator up for a pass at the problem's sizes, keeping its storage when the sizes are the same (a
// solver's passes reuse theirs): H_cc, g_c and the sums zeroed; with `nuisance` H_cn (of the problem's spans, lo and
// hi), the band and g_n sized, their values left to the pass (AccumulateInto's threads zero each its own stretch),
// else released (a thread's own part of a pass).
void Reset(Accumulator* a, int nc, int nn, int width, bool nuisance, const std::vector<int>& lo = {},
           const std::vector<int>& hi = {}) {
  a->Hcc.setZero(nc, nc);
  if (nuisance) {
    a->Hcn.Shape(lo, hi, nn);
    const size_t band = static_cast<size_t>(nn) * width;
    ReserveOnHugePages(&a->band, band);
    a->band.resize(band);
    a->gn.resize(nn);
  } else {
    a->Hcn.Clear();
    a->band = {};
    a->gn.resize(0);
  }
  a->gc.setZero(nc);
  a->chi2 = 0;
  a->m = 0;
  a->chi2_by_family.clear();
  a->rows_by_family.clear();
}

// The records split over n threads by the nuisance columns they meet: thread t takes the records within its stretch
// [split_t, split_t+1) of the trajectory (the stretches cut at equal shares of the rows times the columns), so the
// threads add to disjoint parts of H_cn, the band and g_n, which they share; a record meeting two stretches (a few
// at each cut) is left to `crossing`, added after them; a record meeting no nuisance column goes to the threads in
// turn. *out's H_cn is then the one copy (when each thread had its own, each zeroed, filled and summed it: on
// EuRoC imu_april 154 MB when H_cn was dense).
// *stretch: the n + 1 cuts (stretch t is the nuisance columns [stretch[t], stretch[t + 1]), the last ending at nn).
// spans: each record's RecordNuisanceSpan.
void SplitByStretch(const Problem& p, int n, const std::vector<std::pair<int, int>>& spans,
                    std::vector<std::vector<int>>* lists, std::vector<int>* crossing, std::vector<int>* stretch) {
  const int nn = p.num_nuisance();
  const auto& recs = p.records();
  std::vector<std::pair<int, int>> range(recs.size(), {-1, -1});
  std::vector<double> work(static_cast<size_t>(nn) + 1, 0.0);
  for (size_t ri = 0; ri < recs.size(); ++ri) {
    const ResidualRecord& r = recs[ri];
    const auto [lo, hi] = spans[ri];
    if (hi >= 0) {
      int cols = 0;
      for (size_t k = 0; k < r.params.size(); ++k)
        if (const ParamBlock* b = r.block(k, p.table()); b && b->offset >= 0) cols += b->free;
      range[ri] = {lo, hi};
      work[lo + 1] += static_cast<double>(r.cost->num_residuals()) * cols;
    }
  }
  for (int c = 0; c < nn; ++c) work[c + 1] += work[c];
  std::vector<int> split(n + 1, nn + 1);
  split[0] = 0;
  for (int t = 1, c = 0; t < n; ++t) {
    while (c < nn && work[c + 1] < work[nn] * t / n) ++c;
    split[t] = c;
  }
  lists->assign(n, {});
  crossing->clear();
  int turn = 0;
  for (size_t ri = 0; ri < recs.size(); ++ri) {
    const auto [lo, hi] = range[ri];
    if (hi < 0) {
      (*lists)[turn++ % n].push_back(static_cast<int>(ri));
      continue;
    }
    const int t = static_cast<int>(std::upper_bound(split.begin(), split.end(), lo) - split.begin()) - 1;
    if (hi < split[t + 1])
      (*lists)[t].push_back(static_cast<int>(ri));
    else
      crossing->push_back(static_cast<int>(ri));
  }
  *stretch = split;
  stretch->back() = nn;
}

// One pass over the records into *out: H_cn, the band and g_n straight into it (SplitByStretch), H_cc, g_c and the
// sums by thread (thread 0's in *out, the others' in *spare), then reduced into *out.
void AccumulateInto(const Problem& p, const InformationOptions& o, Accumulator* out, std::vector<Accumulator>* spare) {
  const int n = o.visit ? 1 : std::max(1, o.threads);
  const int nc = p.num_calibration(), nn = p.num_nuisance(), width = BandWidth(o);
  if (static_cast<int>(spare->size()) < n - 1) spare->resize(n - 1);
  std::vector<Accumulator*> acc(n);
  acc[0] = out;
  for (int t = 1; t < n; ++t) acc[t] = &(*spare)[t - 1];
  std::vector<RecordScratch> scratch(n);
  std::vector<std::vector<int>> lists;
  std::vector<int> crossing, stretch;
  std::vector<int> lo, hi;
  std::vector<std::pair<int, int>> spans;
  CalibrationNuisanceSpans(p, &lo, &hi, &spans);
  SplitByStretch(p, n, spans, &lists, &crossing, &stretch);
  Reset(out, nc, nn, width, true, lo, hi);
  for (int t = 1; t < n; ++t) Reset(acc[t], nc, nn, width, false);
  // Each thread zeroes its stretch of H_cn (its columns of every row's span), the band and g_n before adding to it,
  // each part by the thread that then fills it.
  const auto zero_stretch = [&](int t) {
    const int c0 = stretch[t], c1 = stretch[t + 1];
    if (c1 <= c0) return;
    out->Hcn.SetZeroCols(c0, c1);
    std::fill(out->band.begin() + static_cast<size_t>(c0) * width, out->band.begin() + static_cast<size_t>(c1) * width,
              0.0);
    out->gn.segment(c0, c1 - c0).setZero();
  };
  const RecordFn add = [&](int t, int ri, const std::vector<double>& res,
                           const std::vector<std::pair<int, Eigen::MatrixXd>>& tj) {
    Accumulator* a = acc[t];
    double chi2 = 0;
    for (double v : res) chi2 += v * v;
    const Family family = p.records()[ri].family;
    a->chi2 += chi2;
    a->m += static_cast<long>(res.size());
    a->chi2_by_family[family] += chi2;
    a->rows_by_family[family] += static_cast<long>(res.size());
    AddRecord(tj, res, width, a, out, &scratch[t]);
    if (o.visit) o.visit(MakeRecordJacobian(ri, res, tj));
  };
  ForEachRecordIn(p, lists, o.throw_on_failed_evaluation, add, zero_stretch);
  if (!crossing.empty()) ForEachRecordIn(p, {crossing}, o.throw_on_failed_evaluation, add);
  for (int t = 1; t < n; ++t) {
    const Accumulator& b = *acc[t];
    out->Hcc += b.Hcc;
    out->gc += b.gc;
    out->chi2 += b.chi2;
    out->m += b.m;
    for (const auto& [f, v] : b.chi2_by_family) out->chi2_by_family[f] += v;
    for (const auto& [f, v] : b.rows_by_family) out->rows_by_family[f] += v;
  }
}

Accumulator Accumulate(const Problem& p, const InformationOptions& o) {
  Accumulator out;
  std::vector<Accumulator> spare;
  AccumulateInto(p, o, &out, &spare);
  return out;
}

}  // namespace

// Per nuisance column the arrow costs w^2 + 2 w nc + nc^2 (the band, W = L^-1 H_nc, S -= W^T W) and the whole
// matrix (w + a)^2, a the calibration columns alive there: from the first nuisance column each meets to the last.
bool WholeFactorIsCheaper(const Problem& p, int width) {
  const int nc = p.num_calibration(), nn = p.num_nuisance();
  if (nn == 0 || nc == 0) return false;
  std::vector<int> lo, hi;
  CalibrationNuisanceSpans(p, &lo, &hi);
  double alive = 0;  // summed over the nuisance columns
  for (int c = 0; c < nc; ++c) alive += hi[c] - lo[c];
  const double a = alive / nn, w = width;
  const double arrow = w * w + 2 * w * nc + static_cast<double>(nc) * nc, whole = (w + a) * (w + a);
  return 4 * whole < arrow;
}

namespace {

// The diagonal block at column c0 of the band (block x block, symmetric).
Eigen::MatrixXd DiagonalBlock(const Accumulator& A, int c0, int block) {
  Eigen::MatrixXd H(block, block);
  for (int j = 0; j < block; ++j)
    for (int i = j; i < block; ++i) H(i, j) = H(j, i) = A.band[static_cast<size_t>(c0 + j) * block + (i - j)];
  return H;
}


// What the cache is valid for: the options that shape the accumulator, the records and every parameter block's
// constant flag and values (NaN never compares equal: no reuse).
std::vector<double> CacheKey(const Problem& p, const InformationOptions& o) {
  std::vector<double*> blocks;
  p.ceres().GetParameterBlocks(&blocks);
  std::vector<double> key = {static_cast<double>(o.elimination), static_cast<double>(BandWidth(o)),
                             o.throw_on_failed_evaluation ? 1.0 : 0.0, static_cast<double>(p.records().size()),
                             static_cast<double>(blocks.size())};
  for (const double* b : blocks) {
    key.push_back(p.ceres().IsParameterBlockConstant(b) ? 1.0 : 0.0);
    key.insert(key.end(), b, b + p.ceres().ParameterBlockSize(b));
  }
  return key;
}

}  // namespace

struct InformationCache {
  std::vector<double> key;
  Accumulator A;
  // kBanded with nuisance columns, once factored: H_nn = L L^T (LAPACK's band Cholesky) and W = L^-1 H_nc (S = H_cc -
  // W^T W needs only this half of the solve), row-major with the calibration columns in `order` (by their first
  // nuisance row; row j of W is zero beyond its first prefix[j] entries); S once formed; when a caller needs it,
  // X = H_nn^-1 H_nc = L^-T W, row-major, the columns in their own order, formed in W's storage (S formed first: W
  // is not needed after it).
  BandCholesky band;
  bool factored = false, have_s = false, have_x = false;
  std::vector<int> order, prefix;
  RowMajorMatrix W, X;
  Eigen::MatrixXd S;
};

namespace {

// The accumulator at the problem's current values: the cached one when nothing changed since it was computed
// (a pass with a visitor always runs, and refreshes the cache).
std::shared_ptr<InformationCache> Cached(const Problem& p, const InformationOptions& o) {
  std::vector<double> key = CacheKey(p, o);
  std::lock_guard<std::mutex> lock(p.information_mutex());
  std::shared_ptr<InformationCache>& slot = p.information_cache();
  if (slot && !o.visit && slot->key == key) return slot;
  auto c = std::make_shared<InformationCache>();
  c->key = std::move(key);
  c->A = Accumulate(p, o);
  slot = c;
  return c;
}

// The cache's H_nn factored and W = L^-1 H_nc (banded elimination with nuisance columns), the solves over `threads`.
// W's columns are the calibration columns ordered by the first nuisance row they meet: a column is zero above it, and
// so is its column of W, which the forward solve and S's rank update leave out (EuRoC imu_april: 438 of its 447
// calibration columns are bias knots, each meeting the trajectory from its second on; a third of the dense flops).
void EnsureFactored(InformationCache* c, int nn, int width, int threads) {
  if (c->factored) return;
  if (!c->band.Factor(c->A.band, nullptr, nn, width))
    throw SolveError(
        "covariance: the trajectory's information matrix is not positive definite "
        "(a stretch of the trajectory without measurements?)");
  const SpanRows& Hcn = c->A.Hcn;  // row k: H_nc's column k over its span
  const int nc = Hcn.rows();
  std::vector<int> first(nc, nn);
  for (int k = 0; k < nc; ++k)
    if (Hcn.hi(k) > Hcn.lo(k)) first[k] = Hcn.lo(k);
  c->order.resize(nc);
  for (int k = 0; k < nc; ++k) c->order[k] = k;
  std::stable_sort(c->order.begin(), c->order.end(), [&](int a, int b) { return first[a] < first[b]; });
  c->prefix.assign(nn, 0);
  for (int r = 0, k = 0; r < nn; ++r) {
    while (k < nc && first[c->order[k]] <= r) ++k;
    c->prefix[r] = k;
  }
  c->W.resize(nn, nc);
  AdviseHugePages(c->W.data(), sizeof(double) * static_cast<size_t>(c->W.size()));
  const int parts = std::max(1, threads);
  RunOnThreads(parts, [&](int t) {
    const int r0 = nn * t / parts, r1 = nn * (t + 1) / parts;
    if (r1 <= r0) return;
    std::fill(c->W.data() + static_cast<size_t>(r0) * nc, c->W.data() + static_cast<size_t>(r1) * nc, 0.0);
    for (int k = 0; k < nc; ++k) {
      const int j = c->order[k], a = std::max(r0, Hcn.lo(j)), b = std::min(r1, Hcn.hi(j));
      const double* from = Hcn.data() + (b > a ? Hcn.index(j, a) : 0);
      for (int r = a; r < b; ++r) c->W(r, k) = from[r - a];
    }
  });
  if (!c->band.ForwardPrefix(&c->W, c->prefix, threads)) throw SolveError("covariance: the banded solve failed");
  c->factored = true;
}

const Eigen::MatrixXd& SchurComplement(InformationCache* c, int threads);

// ... and X = H_nn^-1 H_nc = L^-T W, its columns back in their own order, in W's storage.
void EnsureX(InformationCache* c, int nn, int width, int threads) {
  EnsureFactored(c, nn, width, threads);
  if (c->have_x) return;
  SchurComplement(c, threads);
  c->X = std::move(c->W);
  c->W = RowMajorMatrix();
  if (!c->band.BackwardRows(&c->X, threads)) throw SolveError("covariance: the banded solve failed");
  const int nc = static_cast<int>(c->X.cols()), parts = std::max(1, threads);
  RunOnThreads(parts, [&](int t) {
    std::vector<double> row(nc);
    for (int r = nn * t / parts; r < nn * (t + 1) / parts; ++r) {
      double* x = c->X.data() + static_cast<size_t>(r) * nc;
      std::copy(x, x + nc, row.begin());
      for (int k = 0; k < nc; ++k) x[c->order[k]] = row[k];
    }
  });
  c->have_x = true;
}

// S = H_cc - W^T W (symmetric), formed once: W's rows by blocks, each block's rank update over the columns its rows
// can have (its last row's prefix), the blocks split over the threads by their flops.
const Eigen::MatrixXd& SchurComplement(InformationCache* cache, int threads) {
  if (cache->have_s) return cache->S;
  const InformationCache& c = *cache;
  const int nn = static_cast<int>(c.W.rows()), nc = static_cast<int>(c.W.cols());
  constexpr int kRows = 256;
  std::vector<std::pair<int, int>> blocks;  // (first row, columns)
  std::vector<double> flops = {0.0};
  for (int r0 = 0; r0 < nn; r0 += kRows) {
    const int a = c.prefix[std::min(nn, r0 + kRows) - 1];
    if (a == 0) continue;
    blocks.push_back({r0, a});
    flops.push_back(flops.back() + static_cast<double>(a) * a);
  }
  const int parts = std::max(1, std::min<int>(threads, static_cast<int>(blocks.size())));
  std::vector<Eigen::MatrixXd> part(parts);
  RunOnThreads(parts, [&](int t) {
    Eigen::MatrixXd& P = part[t];
    P.setZero(nc, nc);
    for (size_t b = 0; b < blocks.size(); ++b) {
      const double mid = 0.5 * (flops[b] + flops[b + 1]);
      if (mid < flops.back() * t / parts || mid >= flops.back() * (t + 1) / parts) continue;
      const auto [r0, a] = blocks[b];
      const int rows = std::min(kRows, nn - r0);
      P.topLeftCorner(a, a).selfadjointView<Eigen::Lower>().rankUpdate(c.W.block(r0, 0, rows, a).transpose());
    }
  });
  for (int t = 1; t < parts; ++t) part[0] += part[t];
  const Eigen::MatrixXd WtW = part[0].selfadjointView<Eigen::Lower>();
  Eigen::MatrixXd& S = cache->S;
  S = c.A.Hcc.selfadjointView<Eigen::Lower>();
  for (int j = 0; j < nc; ++j)
    for (int i = 0; i < nc; ++i) S(c.order[i], c.order[j]) -= WtW(i, j);
  cache->have_s = true;
  return S;
}

}  // namespace

void ComputeNormalEquations(const Problem& p,
                            const InformationOptions& o,
                            NormalEquations* out,
                            std::vector<NormalEquations>* spare) {
  InformationOptions oa = o;
  oa.visit = nullptr;
  AccumulateInto(p, oa, out, spare);
}

void CacheNormalEquations(const Problem& p, const InformationOptions& o, NormalEquations eq) {
  InformationOptions oa = o;
  oa.visit = nullptr;
  auto c = std::make_shared<InformationCache>();
  c->key = CacheKey(p, oa);
  c->A = std::move(eq);
  std::lock_guard<std::mutex> lock(p.information_mutex());
  p.information_cache() = std::move(c);
}

bool TakeCachedNormalEquations(const Problem& p, const InformationOptions& o, NormalEquations* out) {
  InformationOptions oa = o;
  oa.visit = nullptr;
  const std::vector<double> key = CacheKey(p, oa);
  std::lock_guard<std::mutex> lock(p.information_mutex());
  std::shared_ptr<InformationCache>& slot = p.information_cache();
  if (!slot || slot->key != key) return false;
  *out = std::move(slot->A);
  slot.reset();
  return true;
}

Information ComputeInformation(const Problem& p, const InformationOptions& o) {
  const int nc = p.num_calibration(), nn = p.num_nuisance();
  if (nn > 0 && o.elimination == Elimination::kNone)
    throw SolveError("information: nuisance blocks need an elimination (banded or block diagonal)");
  if (o.elimination == Elimination::kBlockDiagonal && nn % o.block != 0)
    throw SolveError("information: the nuisance columns are not a whole number of diagonal blocks");
  const std::shared_ptr<InformationCache> cache = Cached(p, o);
  const Accumulator& A = cache->A;
  Information info;
  info.num_calibration = nc;
  info.num_nuisance = nn;
  if (nn == 0) {
    info.S = A.Hcc;
  } else if (o.elimination == Elimination::kBanded) {
    EnsureFactored(cache.get(), nn, o.band, o.threads);
    info.S = SchurComplement(cache.get(), o.threads);
  } else {
    info.S = A.Hcc;
    for (int c0 = 0; c0 < nn; c0 += o.block) {
      const Eigen::MatrixXd Hbb = DiagonalBlock(A, c0, o.block);
      const Eigen::MatrixXd Hcb = A.Hcn.DenseCols(c0, o.block);
      info.S -= Hcb * Hbb.ldlt().solve(Hcb.transpose());
      if (o.keep_blocks) info.h_nn_blocks.push_back(Hbb);
    }
  }
  info.S = 0.5 * (info.S + info.S.transpose());
  info.chi2 = A.chi2;
  info.num_residuals = A.m;
  info.chi2_by_family = A.chi2_by_family;
  info.rows_by_family = A.rows_by_family;
  if (o.keep_blocks) info.h_cn = A.Hcn.Dense();
  return info;
}

namespace {

// Hutchinson's shares from H^-1 V_g (solve; an empty matrix when it fails): share_g = mean_j z_j^T (H^-1 V_g)_j plus
// the exact part, for every group with rows. False when a solve failed.
bool ProbeShares(const std::function<Eigen::MatrixXd(const Eigen::MatrixXd&)>& solve,
                 const Eigen::MatrixXd& Z,
                 const std::vector<Eigen::MatrixXd>& V,
                 const std::vector<double>& exact,
                 const std::vector<double>& rows,
                 std::vector<double>* share) {
  const int probes = static_cast<int>(Z.cols());
  for (size_t g = 0; g < V.size(); ++g) {
    if (rows[g] == 0) continue;
    if (V[g].isZero(0.0)) {
      (*share)[g] = exact[g];
      continue;
    }
    const Eigen::MatrixXd x = solve(V[g]);
    if (x.rows() != Z.rows()) return false;
    double t = 0;
    for (int j = 0; j < probes; ++j) t += Z.col(j).dot(x.col(j));
    (*share)[g] = t / probes + exact[g];
  }
  return true;
}

// The groups' shares with the whole of H = [Hcc Hcn; Hnc Hnn] as one sparse matrix factored by CHOLMOD in
// WholeMatrix's elimination order (the LM steps' pattern, and the factorisation kept for the problem's structure):
// the calibration columns that touch the trajectory only locally (a bias knot's second or two) then cost no more
// than the band, where the block elimination forms H_nn^-1 H_nc densely for every calibration column (EuRoC
// imu_april: 447 columns, 43,104 knot columns). False, leaving *out as it was, when H is not positive definite (the
// block path then decides).
bool SharesByFullFactor(const Problem& p,
                        const Accumulator& A,
                        int nc,
                        int nn,
                        int width,
                        const Eigen::MatrixXd& Z,
                        const std::vector<Eigen::MatrixXd>& V,
                        const std::vector<std::pair<int, Eigen::RowVectorXd>>& calibration_rows,
                        int threads,
                        GroupRedundancy* out) {
  const int n = nc + nn;
  std::unique_ptr<WholeFactor> whole = TakeWholeFactor(p, width, threads);
  struct ReturnOnExit {
    std::unique_ptr<WholeFactor>* f;
    ~ReturnOnExit() { ReturnWholeFactor(std::move(*f)); }
  } return_on_exit{&whole};
  // The factorisation the last Levenberg-Marquardt step left, when it was of this H with a damping of at most 1e-8
  // of the diagonal (a solve's last trial step, at a radius of 1e8 or more); else H factored here. The damping acts
  // most along the weakest directions: on EuRoC imu_april the shares move by ~2e-6 of themselves, the estimates by
  // 3e-5 of their sigmas, far below the spread of the 8 probes.
  if (!whole->FactorsNear(A, 1e-8) && !whole->Factorize(A, Eigen::VectorXd::Zero(n))) return false;
  std::vector<double> share(V.size(), 0.0), exact(V.size(), 0.0);
  if (!calibration_rows.empty()) {
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(calibration_rows.size()));
    for (size_t k = 0; k < calibration_rows.size(); ++k) R.col(k).head(nc) = calibration_rows[k].second.transpose();
    Eigen::MatrixXd X;
    if (!whole->Solve(R, &X)) return false;
    for (size_t k = 0; k < calibration_rows.size(); ++k) exact[calibration_rows[k].first] += R.col(k).dot(X.col(k));
  }
  const auto solve = [&whole](const Eigen::MatrixXd& Vg) {
    Eigen::MatrixXd x;
    return whole->Solve(Vg, &x) ? x : Eigen::MatrixXd();
  };
  if (!ProbeShares(solve, Z, V, exact, out->rows, &share)) return false;
  out->share = share;
  out->exact = exact;
  out->whole_factor = true;
  return true;
}

// The same shares by blocks: H_nn banded (the cache's band Cholesky), S = Hcc - Hcn Hnn^-1 Hnc (LDLT), and
// H^-1 V by Y = Hnn^-1 Vn, xc = S^-1 (Vc - Hcn Y), xn = Y - Hnn^-1 Hnc xc.
void SharesByBlocks(InformationCache* cache,
                    int nc,
                    int nn,
                    int band,
                    const Eigen::MatrixXd& Z,
                    const std::vector<Eigen::MatrixXd>& V,
                    const std::vector<std::pair<int, Eigen::RowVectorXd>>& calibration_rows,
                    int threads,
                    GroupRedundancy* out) {
  const Accumulator& A = cache->A;
  EnsureX(cache, nn, band, threads);
  const RowMajorMatrix& X = cache->X;
  const Eigen::MatrixXd& S = SchurComplement(cache, threads);
  const Eigen::LDLT<Eigen::MatrixXd> S_ldlt(S);  // SchurComplement's S is symmetric
  if (!calibration_rows.empty()) {
    const Eigen::MatrixXd S_inv = S_ldlt.solve(Eigen::MatrixXd::Identity(nc, nc));
    for (const auto& [g, j] : calibration_rows) out->exact[g] += j * S_inv * j.transpose();
  }
  ProbeShares(
      [&](const Eigen::MatrixXd& Vg) {
        Eigen::MatrixXd Y = Vg.bottomRows(nn);
        if (!cache->band.Solve(&Y, threads)) return Eigen::MatrixXd();
        Eigen::MatrixXd x(nc + nn, Vg.cols());
        x.topRows(nc) = S_ldlt.solve(Eigen::MatrixXd(Vg.topRows(nc) - A.Hcn.Times(Y)));
        x.bottomRows(nn) = Y - X * x.topRows(nc);
        return x;
      },
      Z, V, out->exact, out->rows, &out->share);
}

}  // namespace

namespace {

// fn(g, r0, r1) for each run [r0, r1) of a record's m rows that are all in group g, 0 <= g < num_groups (rows of no
// group skipped).
void ForEachGroupRun(const ResidualRecord& r, int m, const RowGroup& group, int num_groups,
                     const std::function<void(int, int, int)>& fn) {
  for (int r0 = 0; r0 < m;) {
    const int g = group(r, r0);
    int r1 = r0 + 1;
    while (r1 < m && group(r, r1) == g) ++r1;
    if (g >= 0 && g < num_groups) fn(g, r0, r1);
    r0 = r1;
  }
}

}  // namespace

GroupRedundancy ComputeGroupRedundancy(const Problem& p,
                                       const InformationOptions& o,
                                       const RowGroup& group,
                                       int num_groups,
                                       int probes) {
  if (o.elimination != Elimination::kBanded) throw SolveError("group redundancy: banded elimination only");
  const int nc = p.num_calibration(), nn = p.num_nuisance(), n = nc + nn;
  InformationOptions oa = o;
  oa.visit = nullptr;
  const std::shared_ptr<InformationCache> cache = Cached(p, oa);
  const Accumulator& A = cache->A;
  // Rademacher probes over all n columns (calibration first, then nuisance).
  std::mt19937 rng(20261218);
  std::bernoulli_distribution coin(0.5);
  Eigen::MatrixXd Z(n, probes);
  for (int j = 0; j < probes; ++j)
    for (int i = 0; i < n; ++i) Z(i, j) = coin(rng) ? 1.0 : -1.0;
  // V_g = H_g Z, accumulated row by row on every thread: V_g += J_r^T (J_r Z); the partial sums added in thread
  // order. A record on calibration blocks alone (a prior between bias knots) has its share exactly: sum over its
  // rows of J_r S^-1 J_r^T (S^-1 the calibration block of H^-1), from the rows kept aside.
  struct Part {
    std::vector<Eigen::MatrixXd> V;
    std::vector<double> ss, rows;
    std::vector<std::vector<float>> abs_rows;
    std::vector<std::pair<int, Eigen::RowVectorXd>> calibration_rows;
    Eigen::MatrixXd J, Zr, Y, Vr;  // a run of rows: its Jacobian (blocks side by side), Z's rows, J Z, J^T J Z
    std::vector<int> at;            // each block's first column in J
  };
  const int threads = std::max(1, o.threads);
  std::vector<Part> parts(threads);
  for (Part& q : parts) {
    q.V.assign(num_groups, Eigen::MatrixXd::Zero(n, probes));
    q.ss.assign(num_groups, 0.0);
    q.rows.assign(num_groups, 0.0);
    q.abs_rows.assign(num_groups, {});
  }
  ForEachRecord(p, threads, false, [&](int t, int ri, const std::vector<double>& res,
                                       const std::vector<std::pair<int, Eigen::MatrixXd>>& tj) {
    Part& q = parts[t];
    const ResidualRecord& r = p.records()[ri];
    const int m = static_cast<int>(res.size());
    bool calibration_only = true;
    for (const auto& b : tj) calibration_only = calibration_only && b.first >= 0;
    // The record's columns: Z's rows gathered once.
    int K = 0;
    q.at.resize(tj.size());
    for (size_t b = 0; b < tj.size(); ++b) {
      q.at[b] = K;
      K += static_cast<int>(tj[b].second.cols());
    }
    if (!calibration_only) {
      q.Zr.resize(K, probes);
      for (size_t b = 0; b < tj.size(); ++b) {
        const int code = tj[b].first, c0 = code >= 0 ? code : nc + (-code - 1);
        q.Zr.middleRows(q.at[b], tj[b].second.cols()) = Z.middleRows(c0, tj[b].second.cols());
      }
    }
    // Runs of rows of one group: V_g += J^T (J Z) by two products each.
    ForEachGroupRun(r, m, group, num_groups, [&](int g, int r0, int r1) {
      const int nr = r1 - r0;
      for (int row = r0; row < r1; ++row) {
        q.ss[g] += res[row] * res[row];
        q.rows[g] += 1;
        q.abs_rows[g].push_back(static_cast<float>(std::abs(res[row])));
      }
      if (calibration_only) {
        for (int row = r0; row < r1; ++row) {
          Eigen::RowVectorXd j = Eigen::RowVectorXd::Zero(nc);
          for (const auto& [c0, J] : tj) j.segment(c0, J.cols()) += J.row(row);
          q.calibration_rows.push_back({g, std::move(j)});
        }
        return;
      }
      q.J.resize(nr, K);
      for (size_t b = 0; b < tj.size(); ++b) q.J.middleCols(q.at[b], tj[b].second.cols()) = tj[b].second.middleRows(r0, nr);
      q.Y.noalias() = q.J * q.Zr;
      q.Vr.noalias() = q.J.transpose() * q.Y;
      for (size_t b = 0; b < tj.size(); ++b) {
        const int code = tj[b].first, c0 = code >= 0 ? code : nc + (-code - 1);
        q.V[g].middleRows(c0, tj[b].second.cols()) += q.Vr.middleRows(q.at[b], tj[b].second.cols());
      }
    });
  });
  GroupRedundancy out;
  out.ss.assign(num_groups, 0.0);
  out.rows.assign(num_groups, 0.0);
  out.share.assign(num_groups, 0.0);
  out.exact.assign(num_groups, 0.0);
  out.abs_rows.assign(num_groups, {});
  std::vector<Eigen::MatrixXd> V = std::move(parts[0].V);
  std::vector<std::pair<int, Eigen::RowVectorXd>> calibration_rows;
  for (int t = 0; t < threads; ++t) {
    Part& q = parts[t];
    for (int g = 0; g < num_groups; ++g) {
      if (t > 0) V[g] += q.V[g];
      out.ss[g] += q.ss[g];
      out.rows[g] += q.rows[g];
      out.abs_rows[g].insert(out.abs_rows[g].end(), q.abs_rows[g].begin(), q.abs_rows[g].end());
    }
    for (auto& row : q.calibration_rows) calibration_rows.push_back(std::move(row));
    q = Part();
  }
  // share_g = mean_j z_j^T H^-1 V_g,j (+ the exact part): H factored whole (SharesByFullFactor) or by blocks
  // (SharesByBlocks), as InformationOptions::redundancy_factor chooses; the two are the same figures to rounding.
  using F = InformationOptions::Factor;
  const bool whole =
      o.redundancy_factor == F::kWhole || (o.redundancy_factor == F::kAuto && WholeFactorIsCheaper(p, o.band));
  if (!(whole && SharesByFullFactor(p, A, nc, nn, BandWidth(oa), Z, V, calibration_rows, threads, &out)))
    SharesByBlocks(cache.get(), nc, nn, o.band, Z, V, calibration_rows, std::max(1, o.threads), &out);
  return out;
}

BinnedScores ComputeBinnedScores(const Problem& p,
                                 const InformationOptions& o,
                                 const std::function<int(const ResidualRecord&)>& bin,
                                 int num_bins,
                                 const RowGroup& group,
                                 int num_groups,
                                 const std::vector<int>* meat_columns) {
  if (o.elimination != Elimination::kBanded) throw SolveError("binned scores: banded elimination only");
  const int nc = p.num_calibration(), nn = p.num_nuisance();
  std::vector<int> meat;  // the row meat's columns (all without a list)
  if (meat_columns) {
    meat = *meat_columns;
  } else {
    for (int c = 0; c < nc; ++c) meat.push_back(c);
  }
  for (int c : meat)
    if (c < 0 || c >= nc) throw SolveError("binned scores: a row-meat column beyond the calibration columns");
  InformationOptions oa = o;
  oa.visit = nullptr;
  const std::shared_ptr<InformationCache> cache = Cached(p, oa);
  if (nn > 0) EnsureX(cache.get(), nn, o.band, o.threads);
  const RowMajorMatrix& X = cache->X;  // H_nn^-1 H_nc (0 x 0 without nuisance columns: not read)
  // X over the row meat's columns (X itself for all of them).
  const int nm = static_cast<int>(meat.size());
  std::vector<int> meat_at(nc, -1);
  for (int k = 0; k < nm; ++k) meat_at[meat[k]] = k;
  RowMajorMatrix X_meat;
  if (meat_columns) {
    X_meat.resize(nn, nm);
    for (int r = 0; r < nn; ++r)
      for (int k = 0; k < nm; ++k) X_meat(r, k) = X(r, meat[k]);
  }
  const RowMajorMatrix& Xm = meat_columns ? X_meat : X;
  const int threads = std::max(1, o.threads);
  std::vector<BinnedScores> parts(threads);
  struct Scratch {
    Eigen::MatrixXd M, Jn, Xn;
    Eigen::VectorXd v;
  };
  std::vector<Scratch> scratch(threads);
  for (BinnedScores& q : parts) {
    q.G.assign(num_groups, Eigen::MatrixXd::Zero(nc, num_bins));
    q.row_meat = Eigen::MatrixXd::Zero(nc, num_groups);
    q.rows.assign(num_groups, std::vector<long>(num_bins, 0));
  }
  ForEachRecord(p, threads, false, [&](int t, int ri, const std::vector<double>& res,
                                       const std::vector<std::pair<int, Eigen::MatrixXd>>& tj) {
    const ResidualRecord& r = p.records()[ri];
    const int b = bin(r);
    if (b < 0 || b >= num_bins) return;
    BinnedScores& q = parts[t];
    Scratch& w = scratch[t];
    const int m = static_cast<int>(res.size());
    const Eigen::Map<const Eigen::VectorXd> rv(res.data(), m);
    // The row meat needs each row's reduced score over its columns: M = J_c - J_n X_n (m x the meat's columns).
    if (nm > 0) {
      int Kn = 0;
      for (const auto& [code, J] : tj)
        if (code < 0) Kn += static_cast<int>(J.cols());
      w.M.setZero(m, nm);
      for (const auto& [code, J] : tj)
        if (code >= 0)
          for (int j = 0; j < J.cols(); ++j)
            if (meat_at[code + j] >= 0) w.M.col(meat_at[code + j]) += J.col(j);
      if (Kn > 0) {
        w.Jn.resize(m, Kn);
        w.Xn.resize(Kn, nm);
        int at = 0;
        for (const auto& [code, J] : tj) {
          if (code >= 0) continue;
          w.Jn.middleCols(at, J.cols()) = J;
          w.Xn.middleRows(at, J.cols()) = Xm.middleRows(-code - 1, J.cols());
          at += static_cast<int>(J.cols());
        }
        w.M.noalias() -= w.Jn * w.Xn;
      }
    }
    ForEachGroupRun(r, m, group, num_groups, [&](int k, int r0, int r1) {
      const int nr = r1 - r0;
      // The binned scores are linear in the rows: the run's J_c^T r, less X_n^T (J_n^T r) over its nuisance blocks'
      // rows of X (H_cn H_nn^-1 J_n^T r = X^T J_n^T r), without forming a row's reduced score.
      auto gk = q.G[k].col(b);
      for (const auto& [code, J] : tj) {
        if (code >= 0) {
          gk.segment(code, J.cols()).noalias() += J.middleRows(r0, nr).transpose() * rv.segment(r0, nr);
        } else {
          w.v.noalias() = J.middleRows(r0, nr).transpose() * rv.segment(r0, nr);
          gk.noalias() -= X.middleRows(-code - 1, J.cols()).transpose() * w.v;
        }
      }
      q.rows[k][b] += nr;
      if (nm == 0) return;
      w.v.noalias() = w.M.middleRows(r0, nr).cwiseAbs2().transpose() * rv.segment(r0, nr).cwiseAbs2();
      for (int j = 0; j < nm; ++j) q.row_meat(meat[j], k) += w.v[j];
    });
  });
  BinnedScores out = std::move(parts[0]);
  for (int t = 1; t < threads; ++t) {
    for (int k = 0; k < num_groups; ++k) {
      out.G[k] += parts[t].G[k];
      for (int b = 0; b < num_bins; ++b) out.rows[k][b] += parts[t].rows[k][b];
    }
    out.row_meat += parts[t].row_meat;
  }
  return out;
}

Eigen::MatrixXd NeweyWestMeat(const Eigen::MatrixXd& G, int lags) {
  const Eigen::Index n = G.cols();
  Eigen::MatrixXd M = G * G.transpose();
  for (int l = 1; l <= lags && l < n; ++l) {
    const double w = 1.0 - static_cast<double>(l) / (lags + 1);
    const Eigen::MatrixXd X = G.leftCols(n - l) * G.rightCols(n - l).transpose();
    M += w * (X + X.transpose());
  }
  return M;
}

double NeweyWestNullSpread(int lags, int times) {
  double sw2 = 1.0;
  for (int l = 1; l <= lags; ++l) {
    const double w = 1.0 - static_cast<double>(l) / (lags + 1);
    sw2 += 2.0 * w * w;
  }
  return std::sqrt(2.0 * sw2 / std::max(1, times));
}

double GroupRedundancy::TrimmedFactor(int g, double k, int* rejected) const {
  if (rejected) *rejected = 0;
  const double red = Redundancy(g);
  if (rows[g] == 0 || !(red > 0.5)) return 1.0;
  std::vector<float> med = abs_rows[g];  // the median, by a partial sort of a copy
  std::nth_element(med.begin(), med.begin() + med.size() / 2, med.end());
  const double limit = k * 1.482602 * med[med.size() / 2] * std::sqrt(rows[g] / red);
  double ss_in = 0;
  long kept = 0;
  for (float a : abs_rows[g]) {
    if (a > limit) continue;
    ss_in += static_cast<double>(a) * a;
    ++kept;
  }
  if (rejected) *rejected = static_cast<int>(abs_rows[g].size() - kept);
  if (kept == 0) return 1.0;
  return std::sqrt(ss_in / (red * kept / rows[g]));
}

Information ComputeCeresInformation(Problem& p) {
  std::vector<const double*> blocks;
  for (const auto& b : p.table().blocks())
    if (b.role == BlockRole::kCalibration && b.used && b.offset >= 0) blocks.push_back(b.data);
  ceres::Covariance::Options o;
  o.algorithm_type = ceres::SPARSE_QR;
  o.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  o.apply_loss_function = true;
  ceres::Covariance cov(o);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < blocks.size(); ++i)
    for (size_t j = i; j < blocks.size(); ++j) pairs.push_back({blocks[i], blocks[j]});
  if (!cov.Compute(pairs, &p.ceres())) throw SolveError("ceres::Covariance failed (rank-deficient problem?)");
  const int n = p.num_calibration();
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(n, n);
  cov.GetCovarianceMatrixInTangentSpace(blocks, C.data());
  Information info;
  info.S = Eigen::MatrixXd(C).inverse();
  info.S = 0.5 * (info.S + info.S.transpose());
  double cost = 0;
  p.ceres().Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  info.chi2 = 2 * cost;
  info.num_residuals = p.ceres().NumResiduals();
  info.num_calibration = n;
  info.num_nuisance = p.num_nuisance();
  return info;
}

}  // namespace rigcal
