#include "whole_matrix.h"

#include <algorithm>
#include <mutex>

#include <Eigen/Cholesky>

#include "rigcal/core/parallel.h"

namespace rigcal {

WholeMatrix::WholeMatrix(const Problem& p, int width)
    : nc_(p.num_calibration()), nn_(p.num_nuisance()), width_(width) {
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
  // H_cn's spans (its layout as the normal equations have it): each calibration column's nuisance columns
  // [lo, hi), from the first to the last it meets.
  std::vector<int> lo, hi;
  CalibrationNuisanceSpans(p, &lo, &hi);
  // The elimination order: order_[J] is the column (calibration 0..nc-1, nuisance nc + r) at position J.
  std::vector<int> first(nc_, -1), last(nc_, -1);  // the first and last nuisance column each calibration column meets
  for (int c = 0; c < nc_; ++c)
    if (hi[c] > lo[c]) first[c] = lo[c], last[c] = hi[c] - 1;
  order_.reserve(n);
  if (nn_ >= kTwoWayMinColumns && width_ >= 1) {
    // Two halves and a separator (WholeFactor factors the halves on two threads): the nuisance columns before m, the
    // width - 1 after it (no band entry then joins the halves), and the rest. A calibration column goes with the
    // half all its nuisance columns are in, else (the global ones, a bias knot across the cut) with the separator;
    // two calibration columns of different halves that share a record both go to the separator. The first half in
    // time order with each calibration column after the last nuisance column it meets (as the one-way order); the
    // second half backwards in time with each after the first it meets, so that the separator is at the end of
    // both halves and their factors' solves against it stay short.
    const int m = nn_ / 2, m2 = std::min(nn_, m + width_ - 1);
    std::vector<int> part(nc_, 2);  // 0: first half, 1: second half, 2: separator
    for (int c = 0; c < nc_; ++c) {
      if (last[c] >= 0 && last[c] < m) part[c] = 0;
      if (first[c] >= m2) part[c] = 1;
    }
    for (bool moved = true; moved;) {
      moved = false;
      for (int c = 0; c < nc_; ++c)
        for (int d = c + 1; d < nc_; ++d)
          if (meets_cc[c][d] && part[c] != 2 && part[d] != 2 && part[c] != part[d]) {
            part[c] = part[d] = 2;
            moved = true;
          }
    }
    std::vector<std::vector<int>> after(nn_);
    for (int c = 0; c < nc_; ++c)
      if (part[c] == 0) after[last[c]].push_back(c);
      else if (part[c] == 1) after[first[c]].push_back(c);
    for (int r = 0; r < m; ++r) {
      order_.push_back(nc_ + r);
      for (int c : after[r]) order_.push_back(c);
    }
    halves_[0] = static_cast<int>(order_.size());
    for (int r = nn_ - 1; r >= m2; --r) {
      order_.push_back(nc_ + r);
      for (int c : after[r]) order_.push_back(c);
    }
    halves_[1] = static_cast<int>(order_.size()) - halves_[0];
    for (int r = m; r < m2; ++r) order_.push_back(nc_ + r);
    for (int c = 0; c < nc_; ++c)
      if (part[c] == 2) order_.push_back(c);
  } else {
    std::vector<std::vector<int>> after(nn_ + 1);  // calibration columns placed after nuisance column r (nn: the end)
    for (int c = 0; c < nc_; ++c) after[last[c] < 0 || last[c] == nn_ - 1 ? nn_ : last[c]].push_back(c);
    for (int r = 0; r <= nn_; ++r) {
      if (r < nn_) order_.push_back(nc_ + r);
      for (int c : after[r]) order_.push_back(c);
    }
  }
  position_.assign(n, 0);
  for (int J = 0; J < n; ++J) position_[order_[J]] = J;
  // The entries of the original lower triangle, each with where its value comes from.
  SpanRows hcn;
  hcn.Shape(lo, hi, nn_, false);
  std::vector<Entry> entries;
  entries.reserve(static_cast<size_t>(nn_) * width_);
  for (int j = 0; j < nc_; ++j) {
    for (int i = j; i < nc_; ++i)
      if (i == j || meets_cc[j][i]) entries.push_back(Make(i, j, 0, i + static_cast<long>(j) * nc_));
    for (int r = 0; r < nn_; ++r)
      if (meets[j][r]) entries.push_back(Make(nc_ + r, j, 1, hcn.index(j, r)));
  }
  for (int c = 0; c < nn_; ++c)
    for (int off = 0; off < width_ && c + off < nn_; ++off)
      entries.push_back(Make(nc_ + c + off, nc_ + c, 2, static_cast<long>(c) * width_ + off));
  // By column, then by row within each column: a counting pass over the columns (EuRoC imu_april: 2.3 M entries, a
  // comparison sort of them took 0.1 s), each column's few dozen entries then sorted in place.
  {
    std::vector<int> at(n + 1, 0);
    for (const Entry& e : entries) ++at[e.col + 1];
    for (int J = 0; J < n; ++J) at[J + 1] += at[J];
    std::vector<Entry> by_col(entries.size());
    std::vector<int> next(at.begin(), at.end() - 1);
    for (const Entry& e : entries) by_col[next[e.col]++] = e;
    const auto by_row = [](const Entry& a, const Entry& b) { return a.row < b.row; };
    for (int J = 0; J < n; ++J)
      if (!std::is_sorted(by_col.begin() + at[J], by_col.begin() + at[J + 1], by_row))
        std::sort(by_col.begin() + at[J], by_col.begin() + at[J + 1], by_row);
    entries = std::move(by_col);
  }
  std::vector<int> outer(n + 1, 0), inner(entries.size());
  diagonal_.assign(n, -1);
  for (size_t k = 0; k < entries.size(); ++k) {
    const Entry& e = entries[k];
    inner[k] = e.row;
    outer[e.col + 1] = static_cast<int>(k + 1);
    if (e.row == e.col) diagonal_[order_[e.col]] = static_cast<int>(k);
    sources_[e.source].push_back({static_cast<int>(k), e.index});
  }
  for (int J = 0; J < n; ++J) outer[J + 1] = std::max(outer[J + 1], outer[J]);
  H_.resize(n, n);
  H_.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), H_.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), H_.innerIndexPtr());
  std::fill(H_.valuePtr(), H_.valuePtr() + inner.size(), 0.0);
  diagonal_entry_.assign(inner.size(), 0);
  for (int i = 0; i < n; ++i) diagonal_entry_[diagonal_[i]] = 1;
}

namespace {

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

std::mutex g_whole_mutex;
std::vector<std::unique_ptr<WholeFactor>> g_whole_free;  // at most kKeptWholeFactors, the latest last
constexpr size_t kKeptWholeFactors = 2;

}  // namespace

std::unique_ptr<WholeFactor> TakeWholeFactor(const Problem& p, int width, int threads) {
  std::vector<int> key = StructureKey(p, width);
  {
    std::lock_guard<std::mutex> lock(g_whole_mutex);
    for (auto it = g_whole_free.begin(); it != g_whole_free.end(); ++it)
      if ((*it)->key == key) {
        std::unique_ptr<WholeFactor> f = std::move(*it);
        g_whole_free.erase(it);
        f->threads = threads;
        return f;
      }
  }
  auto f = std::make_unique<WholeFactor>();
  f->threads = threads;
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

// The two halves' CHOLMOD factors and the separator's dense part (WholeFactor::TwoWay in whole_matrix.h).
struct WholeFactor::TwoWay {
  struct Half {
    int offset = 0, n = 0;              // positions [offset, offset + n)
    std::vector<int> p, i;              // the half's upper triangle (its own row numbers); values in H's storage
    cholmod_common c;
    cholmod_factor* L = nullptr;
    Eigen::MatrixXd Y;                  // n x ns: Lk^-1 Bk
    Eigen::MatrixXd YtY;                // ns x ns: Y^T Y
    std::vector<int> from;              // per separator column: Y's first row that can be nonzero
    bool ok = false;
    Half() { cholmod_start(&c); }
    ~Half() {
      if (L) cholmod_free_factor(&L, &c);
      cholmod_finish(&c);
    }
    Half(const Half&) = delete;
    Half& operator=(const Half&) = delete;
    // x <- L^-1 x from row r0 on (the rows above it zero), and x <- L^-T x.
    void Forward(double* x, int r0) const {
      const int* Lp = static_cast<const int*>(L->p);
      const int* Li = static_cast<const int*>(L->i);
      const int* Lnz = static_cast<const int*>(L->nz);
      const double* Lx = static_cast<const double*>(L->x);
      for (int j = r0; j < n; ++j) {
        if (x[j] == 0.0) continue;
        const double xj = x[j] /= Lx[Lp[j]];
        for (int k = Lp[j] + 1; k < Lp[j] + Lnz[j]; ++k) x[Li[k]] -= Lx[k] * xj;
      }
    }
    void Backward(double* x) const {
      const int* Lp = static_cast<const int*>(L->p);
      const int* Li = static_cast<const int*>(L->i);
      const int* Lnz = static_cast<const int*>(L->nz);
      const double* Lx = static_cast<const double*>(L->x);
      for (int j = n - 1; j >= 0; --j) {
        double t = x[j];
        for (int k = Lp[j] + 1; k < Lp[j] + Lnz[j]; ++k) t -= Lx[k] * x[Li[k]];
        x[j] = t / Lx[Lp[j]];
      }
    }
  };
  Half half[2];
  int ns = 0;                      // separator columns, positions [n1 + n2, n)
  Eigen::LLT<Eigen::MatrixXd> Ls;  // of Hss - Y1^T Y1 - Y2^T Y2

  // work(half k) for k = 0, 1: each on a thread of its own when threads >= 2, else both in turn on this one.
  template <class Work>
  void EachHalf(int threads, Work work) {
    if (threads < 2) {
      for (Half& h : half) work(h);
      return;
    }
    RunOnThreads(2, [&](int t) { work(half[t]); });
  }
};

namespace {

// The half's matrix for CHOLMOD: its columns of H's upper triangle (rows within the half), the values in place.
cholmod_sparse HalfView(WholeFactor::TwoWay::Half& h, const Eigen::SparseMatrix<double>& H) {
  cholmod_sparse A{};
  A.nrow = A.ncol = static_cast<size_t>(h.n);
  A.nzmax = static_cast<size_t>(h.p.back());
  A.p = h.p.data();
  A.i = h.i.data();
  A.x = const_cast<double*>(H.valuePtr()) + H.outerIndexPtr()[h.offset];
  A.stype = 1;  // the upper triangle
  A.itype = CHOLMOD_INT;
  A.xtype = CHOLMOD_REAL;
  A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1;
  A.packed = 1;
  return A;
}

// Factors the half (the analysis the first time): false when it is not positive definite.
bool FactorHalf(WholeFactor::TwoWay::Half& h, const Eigen::SparseMatrix<double>& H) {
  cholmod_sparse A = HalfView(h, H);
  if (!h.L) {
    h.c.nmethods = 1;
    h.c.method[0].ordering = CHOLMOD_NATURAL;
    h.c.postorder = 0;
    h.c.supernodal = CHOLMOD_SIMPLICIAL;
    h.c.final_ll = 1;
    h.c.final_asis = 0;
    h.c.final_super = 0;
    h.c.final_pack = 1;
    h.c.final_monotonic = 1;
    h.c.final_resymbol = 0;
    h.c.print = 0;
    h.L = cholmod_analyze(&A, &h.c);
    if (!h.L) return false;
  }
  if (!cholmod_factorize(&A, h.L, &h.c)) return false;
  return h.c.status == CHOLMOD_OK && h.L->minor == h.L->n && h.L->is_ll && !h.L->is_super;
}

}  // namespace

bool WholeFactor::Factorize(const NormalEquations& eq, const Eigen::VectorXd& d) {
  matrix->Fill(eq, d);
  const Eigen::SparseMatrix<double>& H = matrix->View();
  const auto [n1, n2] = matrix->halves();
  if (n1 > 0 && n2 > 0 && !one_way) {
    if (!two_way) {
      two_way = std::make_shared<TwoWay>();
      const int* outer = H.outerIndexPtr();
      const int* inner = H.innerIndexPtr();
      for (int k = 0; k < 2; ++k) {
        TwoWay::Half& h = two_way->half[k];
        h.offset = k == 0 ? 0 : n1;
        h.n = k == 0 ? n1 : n2;
        h.p.resize(h.n + 1);
        for (int j = 0; j <= h.n; ++j) h.p[j] = outer[h.offset + j] - outer[h.offset];
        h.i.assign(inner + outer[h.offset], inner + outer[h.offset + h.n]);
        for (int& r : h.i) r -= h.offset;
        // Every entry of a half's columns within the half (WholeMatrix's order guarantees it; were it not so, the
        // matrix is factored as one, in the same order).
        for (int r : h.i)
          if (r < 0 || r >= h.n) one_way = true;
      }
      two_way->ns = static_cast<int>(H.cols()) - n1 - n2;
      if (one_way) {
        two_way.reset();
        return Factorize(eq, d);
      }
    }
    TwoWay& tw = *two_way;
    tw.EachHalf(threads, [&](TwoWay::Half& h) { h.ok = FactorHalf(h, H); });
    factored = tw.half[0].ok && tw.half[1].ok;
    if (!factored) return false;
    // The separator's columns: their entries in each half (Bk) and among themselves (Hss, upper).
    const int ns = tw.ns, s0 = n1 + n2;
    const int* outer = H.outerIndexPtr();
    const int* inner = H.innerIndexPtr();
    const double* values = H.valuePtr();
    Eigen::MatrixXd Hss = Eigen::MatrixXd::Zero(ns, ns);
    for (TwoWay::Half& h : tw.half) {
      h.Y.setZero(h.n, ns);
      h.from.assign(ns, h.n);
    }
    for (int j = 0; j < ns; ++j)
      for (int k = outer[s0 + j]; k < outer[s0 + j + 1]; ++k) {
        const int r = inner[k];
        if (r >= s0) {
          Hss(r - s0, j) = Hss(j, r - s0) = values[k];
          continue;
        }
        TwoWay::Half& h = tw.half[r < n1 ? 0 : 1];
        h.Y(r - h.offset, j) = values[k];
        h.from[j] = std::min(h.from[j], r - h.offset);
      }
    tw.EachHalf(threads, [&](TwoWay::Half& h) {
      for (int j = 0; j < ns; ++j)
        if (h.from[j] < h.n) h.Forward(h.Y.col(j).data(), h.from[j]);
      // Y^T Y over the rows where both columns can be nonzero.
      h.YtY = Eigen::MatrixXd::Zero(ns, ns);
      for (int a = 0; a < ns; ++a)
        for (int b = a; b < ns; ++b) {
          const int r0 = std::max(h.from[a], h.from[b]);
          if (r0 >= h.n) continue;
          h.YtY(a, b) = h.YtY(b, a) = h.Y.col(a).tail(h.n - r0).dot(h.Y.col(b).tail(h.n - r0));
        }
    });
    tw.Ls.compute(Hss - tw.half[0].YtY - tw.half[1].YtY);
    factored = tw.Ls.info() == Eigen::Success;
    return factored;
  }
  if (!analysed) {
    // The matrix's own elimination order (WholeMatrix), unpermuted: no postordering, and the upper triangle
    // factorised as it is stored (no transpose at each factorisation).
    chol.cholmod().nmethods = 1;
    chol.cholmod().method[0].ordering = CHOLMOD_NATURAL;
    chol.cholmod().postorder = 0;
    chol.analyzePattern(H);
    analysed = true;
  }
  chol.factorize(H);
  factored = chol.info() == Eigen::Success;
  return factored;
}

bool WholeFactor::Solve(const Eigen::MatrixXd& b, Eigen::MatrixXd* x) {
  if (two_way) {
    if (!factored) return false;
    TwoWay& tw = *two_way;
    const int ns = tw.ns;
    Eigen::MatrixXd y = matrix->ToOrder(b);
    const int m = static_cast<int>(y.cols());
    // Forward: z_k = L_k^-1 b_k, z_s = Ls^-1 (b_s - Y1^T z1 - Y2^T z2); backward: x_s = Ls^-T z_s,
    // x_k = L_k^-T (z_k - Y_k x_s).
    tw.EachHalf(threads, [&](const TwoWay::Half& h) {
      for (int c = 0; c < m; ++c) h.Forward(y.col(c).data() + h.offset, 0);
    });
    Eigen::MatrixXd zs = y.bottomRows(ns);
    for (const TwoWay::Half& h : tw.half) zs.noalias() -= h.Y.transpose() * y.middleRows(h.offset, h.n);
    tw.Ls.matrixL().solveInPlace(zs);
    tw.Ls.matrixU().solveInPlace(zs);
    y.bottomRows(ns) = zs;
    tw.EachHalf(threads, [&](const TwoWay::Half& h) {
      y.middleRows(h.offset, h.n).noalias() -= h.Y * zs;
      for (int c = 0; c < m; ++c) h.Backward(y.col(c).data() + h.offset);
    });
    if (!y.allFinite()) return false;
    *x = matrix->FromOrder(y);
    return true;
  }
  const Eigen::MatrixXd y = chol.solve(matrix->ToOrder(b));
  if (chol.info() != Eigen::Success || !y.allFinite()) return false;
  *x = matrix->FromOrder(y);
  return true;
}

}  // namespace rigcal
