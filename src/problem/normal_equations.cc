#include "rigcal/problem/normal_equations.h"

#include <algorithm>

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
  if (allocate)
    data_.resize(static_cast<size_t>(at));
  else
    data_ = {};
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

void CalibrationNuisanceSpans(const Problem& p, std::vector<int>* lo, std::vector<int>* hi) {
  const int nc = p.num_calibration(), nn = p.num_nuisance();
  lo->assign(nc, nn);
  hi->assign(nc, 0);
  for (const ResidualRecord& r : p.records()) {
    int a = nn, b = -1;
    for (size_t k = 0; k < r.params.size(); ++k) {
      const ParamBlock* blk = r.block(k, p.table());
      if (!blk || blk->offset < 0 || blk->role == BlockRole::kCalibration) continue;
      a = std::min(a, blk->offset);
      b = std::max(b, blk->offset + blk->free);
    }
    if (b < 0) continue;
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
