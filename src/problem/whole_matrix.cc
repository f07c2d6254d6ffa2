#include "whole_matrix.h"

#include <algorithm>
#include <mutex>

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
  // The entries of the original lower triangle, each with where its value comes from (H_cn's layout as the
  // normal equations have it).
  std::vector<int> lo, hi;
  CalibrationNuisanceSpans(p, &lo, &hi);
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

bool WholeFactor::Factorize(const NormalEquations& eq, const Eigen::VectorXd& d) {
  matrix->Fill(eq, d);
  const Eigen::SparseMatrix<double>& H = matrix->View();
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
  const Eigen::MatrixXd y = chol.solve(matrix->ToOrder(b));
  if (chol.info() != Eigen::Success || !y.allFinite()) return false;
  *x = matrix->FromOrder(y);
  return true;
}

}  // namespace rigcal
