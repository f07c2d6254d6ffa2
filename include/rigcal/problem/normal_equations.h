// The normal equations of a problem's records, the one accumulation under the information (information.h) and the
// solver of lm.h.
#pragma once

#include <Eigen/Core>
#include <map>
#include <utility>
#include <vector>

#include "rigcal/problem/problem.h"

namespace rigcal {

// A matrix stored by rows, each row only over a span [lo, hi) of its columns (structurally zero elsewhere), the spans
// one after the other in one array: H_cn, each calibration column's row over the nuisance columns its records meet.
// EuRoC imu_april: 447 rows of 43,104 columns, 438 of them bias knots that meet about two seconds of the trajectory
// (1,200 columns), 7 MB in place of a dense 154 MB.
class SpanRows {
 public:
  // The shape: row r over [lo[r], hi[r]) (empty when hi[r] <= lo[r]), of `cols` columns. Keeps the storage when the
  // shape is the one it has; the values are then as they were, else unset. allocate false: the layout (index) only.
  void Shape(const std::vector<int>& lo, const std::vector<int>& hi, int cols, bool allocate = true);
  void Clear() { *this = SpanRows(); }

  int rows() const { return static_cast<int>(lo_.size()); }
  int cols() const { return cols_; }
  int lo(int r) const { return lo_[r]; }
  int hi(int r) const { return hi_[r]; }
  // Where entry (r, c) is in data(), lo(r) <= c < hi(r).
  long index(int r, int c) const { return off_[r] + (c - lo_[r]); }
  double* data() { return data_.data(); }
  const double* data() const { return data_.data(); }
  size_t size() const { return data_.size(); }

  // Entry (r, c): zero outside the row's span.
  double operator()(int r, int c) const { return c >= lo_[r] && c < hi_[r] ? data_[index(r, c)] : 0.0; }
  // Zeroes every row's entries in columns [c0, c1).
  void SetZeroCols(int c0, int c1);
  // The dense matrix, and its columns [c0, c0 + k).
  Eigen::MatrixXd Dense() const { return DenseCols(0, cols_); }
  Eigen::MatrixXd DenseCols(int c0, int k) const;
  // The transpose, dense (cols x rows), into *out.
  void DenseTransposeInto(Eigen::MatrixXd* out) const;
  // This matrix times y (cols x k).
  Eigen::MatrixXd Times(const Eigen::MatrixXd& y) const;

 private:
  std::vector<int> lo_, hi_;
  std::vector<long> off_;
  long total_ = 0;
  int cols_ = 0;
  std::vector<double> data_;
};

// A record's nuisance columns [first, last], from its free nuisance blocks; {nn, -1} when it meets none.
std::pair<int, int> RecordNuisanceSpan(const ResidualRecord& r, const BlockTable& table, int nn);

// H_cn's shape for a problem: each calibration column's nuisance columns, from the first to the last its records
// meet (the free blocks of each record; a column meeting none: an empty span).
// *record_spans, when given: each record's RecordNuisanceSpan, found on the way.
void CalibrationNuisanceSpans(const Problem& p, std::vector<int>* lo, std::vector<int>* hi,
                              std::vector<std::pair<int, int>>* record_spans = nullptr);

// The normal equations at a problem's values: H = J^T J as H_cc (num_calibration^2, both triangles), H_cn
// (num_calibration x num_nuisance, SpanRows of CalibrationNuisanceSpans' shape) and the lower band of H_nn
// (band[col * width + (row - col)], width = InformationOptions' band or block), and the gradient g = J^T r (gc, gn),
// r the whitened residuals (robust losses inside the functors); chi2 = r^T r. The one accumulation under the
// information and the solver of lm.h.
struct NormalEquations {
  Eigen::MatrixXd Hcc;
  SpanRows Hcn;
  std::vector<double> band;
  Eigen::VectorXd gc, gn;
  double chi2 = 0;
  long m = 0;
  std::map<Family, double> chi2_by_family;
  std::map<Family, long> rows_by_family;
};

}  // namespace rigcal
