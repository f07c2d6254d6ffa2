#include "rigcal/problem/normal_equations.h"

#include <algorithm>

#include "rigcal/core/memory.h"

namespace rigcal {

void SpanRows::Shape(const std::vector<int>& lo, const std::vector<int>& hi, int cols, bool allocate) {
  if (cols == cols_ && lo == lo_ && hi == hi_ && (!allocate || data_.size() == static_cast<size_t>(total_))) return;
  lo_ = lo;
  hi_ = hi;
  cols_ = cols;
  off_.resize(lo.size());
  long at = 0;
  for (size_t r = 0; r < lo.size(); ++r) {
    off_[r] = at;
    at += std::max(0, hi_[r] - lo_[r]);
  }
  total_ = at;
  data_ = {};
  if (allocate) {
    // On huge pages where the kernel offers them (core/memory.h): a pass reaches every calibration row at the
    // knots of each record, one page apart per row on small pages.
    ReserveOnHugePages(&data_, static_cast<size_t>(at));
    data_.resize(static_cast<size_t>(at));
  }
}

void SpanRows::SetZeroCols(int c0, int c1) {
  for (int r = 0; r < rows(); ++r) {
    const int a = std::max(c0, lo_[r]), b = std::min(c1, hi_[r]);
    if (b > a) std::fill(data_.begin() + index(r, a), data_.begin() + index(r, b), 0.0);
  }
}

Eigen::MatrixXd SpanRows::DenseCols(int c0, int k) const {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(rows(), k);
  for (int r = 0; r < rows(); ++r)
    for (int c = std::max(c0, lo_[r]); c < std::min(c0 + k, hi_[r]); ++c) out(r, c - c0) = data_[index(r, c)];
  return out;
}

Eigen::MatrixXd SpanRows::Times(const Eigen::MatrixXd& y) const {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(rows(), y.cols());
  for (int r = 0; r < rows(); ++r)
    if (hi_[r] > lo_[r])
      out.row(r) = Eigen::Map<const Eigen::RowVectorXd>(data_.data() + off_[r], hi_[r] - lo_[r]) *
                   y.middleRows(lo_[r], hi_[r] - lo_[r]);
  return out;
}

void SpanRows::DenseTransposeInto(Eigen::MatrixXd* out) const {
  out->setZero(cols_, rows());
  for (int r = 0; r < rows(); ++r)
    for (int c = lo_[r]; c < hi_[r]; ++c) (*out)(c, r) = data_[index(r, c)];
}

std::pair<int, int> RecordNuisanceSpan(const ResidualRecord& r, const BlockTable& table, int nn) {
  int lo = nn, hi = -1;
  for (size_t k = 0; k < r.params.size(); ++k) {
    const ParamBlock* b = r.block(k, table);
    if (!b || b->offset < 0 || b->role == BlockRole::kCalibration) continue;
    lo = std::min(lo, b->offset);
    hi = std::max(hi, b->offset + b->free - 1);
  }
  return {lo, hi};
}

void CalibrationNuisanceSpans(const Problem& p, std::vector<int>* lo, std::vector<int>* hi,
                              std::vector<std::pair<int, int>>* record_spans) {
  const int nc = p.num_calibration(), nn = p.num_nuisance();
  lo->assign(nc, nn);
  hi->assign(nc, 0);
  if (record_spans) record_spans->resize(p.records().size());
  for (size_t ri = 0; ri < p.records().size(); ++ri) {
    const ResidualRecord& r = p.records()[ri];
    const auto [a, last] = RecordNuisanceSpan(r, p.table(), nn);
    if (record_spans) (*record_spans)[ri] = {a, last};
    if (last < 0) continue;
    const int b = last + 1;
    for (size_t k = 0; k < r.params.size(); ++k) {
      const ParamBlock* blk = r.block(k, p.table());
      if (!blk || blk->offset < 0 || blk->role != BlockRole::kCalibration) continue;
      for (int c = blk->offset; c < blk->offset + blk->free; ++c) {
        (*lo)[c] = std::min((*lo)[c], a);
        (*hi)[c] = std::max((*hi)[c], b);
      }
    }
  }
  for (int c = 0; c < nc; ++c)
    if ((*hi)[c] <= (*lo)[c]) (*lo)[c] = (*hi)[c] = 0;
}

}  // namespace rigcal
