// The Cholesky factor of a symmetric positive definite band matrix by LAPACK (dpbtrf), and triangular solves with it
// whose right-hand sides are split over threads. Storage: LAPACK's lower band form, the entry (row, col), col <= row
// < col + width, at band[col * width + (row - col)] (information.h's NormalEquations::band).
// Internal to the problem layer (information.cc, lm.cc).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <utility>
#include <vector>

#include "rigcal/core/memory.h"
#include "rigcal/core/parallel.h"

extern "C" {
void dpbtrf_(const char* uplo, const int* n, const int* kd, double* ab, const int* ldab, int* info);
}

namespace rigcal {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class BandCholesky {
 public:
  // Factors band + diag(add) (add over the n columns, or null) in this factor's own storage, which is kept from one
  // factorisation to the next of the same size (a solver's iterations allocate and page-fault nothing: 8 MB a
  // factorisation on EuRoC's spline fit); false when the matrix is not positive definite.
  bool Factor(const std::vector<double>& band, const double* add, int n, int width) {
    ReserveOnHugePages(&ab_, band.size());
    ab_.assign(band.begin(), band.end());
    if (add)
      for (int c = 0; c < n; ++c) ab_[static_cast<size_t>(c) * width] += add[c];
    n_ = n;
    width_ = width;
    const int kd = width - 1;
    int info = 0;
    if (n > 0) dpbtrf_("L", &n_, &kd, ab_.data(), &width_, &info);
    factored_ = info == 0;
    return factored_;
  }
  bool factored() const { return factored_; }

  // B <- L^-1 B (trans false) or L^-T B (trans true), B n x k, its columns split over the threads; false when L has
  // a zero on its diagonal (as dtbtrs). All of a thread's columns go through L together: forward, column j of L
  // updates the next width - 1 rows of every column at once (a rank-one update); backward, row j takes one product
  // of L's column with the rows below. Half the time of LAPACK's dtbtrs (Debian's reference BLAS dtbsv, a column at
  // a time) on the seed experiment's 65 k x 51, one thread: forward 0.048 against 0.11 s, backward 0.10 against 0.20.
  bool Triangular(bool trans, Eigen::MatrixXd* B, int threads) const {
    const int k = static_cast<int>(B->cols());
    if (n_ == 0 || k == 0) return true;
    const int kd = width_ - 1, parts = std::max(1, std::min(threads, k));
    if (!NonZeroDiagonal()) return false;
    RunOnThreads(parts, [&](int t) {
      const int c0 = k * t / parts, c1 = k * (t + 1) / parts, cols = c1 - c0;
      if (cols <= 0) return;
      auto X = B->middleCols(c0, cols);
      if (!trans) {
        for (int j = 0; j < n_; ++j) {
          const double* l = ab_.data() + static_cast<size_t>(j) * width_;
          X.row(j) /= l[0];
          const int m = std::min(kd, n_ - 1 - j);
          if (m > 0)
            X.middleRows(j + 1, m).noalias() -= Eigen::Map<const Eigen::VectorXd>(l + 1, m) * X.row(j);
        }
      } else {
        for (int j = n_ - 1; j >= 0; --j) {
          const double* l = ab_.data() + static_cast<size_t>(j) * width_;
          const int m = std::min(kd, n_ - 1 - j);
          if (m > 0)
            X.row(j).noalias() -= Eigen::Map<const Eigen::VectorXd>(l + 1, m).transpose() * X.middleRows(j + 1, m);
          X.row(j) /= l[0];
        }
      }
    });
    return true;
  }

  // B <- L^-1 B for a row-major B (n x k) whose row j is zero beyond its first prefix[j] entries, prefix
  // non-decreasing: L^-1 B has the same zeros (its row j depends on B's rows up to j), and the work is the prefixes'
  // (the calibration columns in the order of their first nuisance row: a bias knot's columns from their second of
  // the recording on). Rows are contiguous, so the update of the next width - 1 rows by row j is a set of axpys.
  // The columns are split over the threads by their work. False when L has a zero on its diagonal.
  bool ForwardPrefix(RowMajorMatrix* B, const std::vector<int>& prefix, int threads) const {
    const int k = static_cast<int>(B->cols());
    if (n_ == 0 || k == 0) return true;
    if (static_cast<int>(prefix.size()) != n_ || B->rows() != n_) return false;
    if (!NonZeroDiagonal()) return false;
    // Column c's work: the rows from the first whose prefix covers it.
    std::vector<double> work(k + 1, 0.0);
    for (int j = 0, c = 0; j < n_; ++j)
      for (; c < std::min(prefix[j], k); ++c) work[c + 1] = n_ - j;
    for (int c = 0; c < k; ++c) work[c + 1] += work[c];
    const int parts = std::max(1, std::min(threads, k));
    std::vector<int> split(parts + 1, k);
    split[0] = 0;
    for (int t = 1, c = 0; t < parts; ++t) {
      while (c < k && work[c] < work[k] * t / parts) ++c;
      split[t] = c;
    }
    const int kd = width_ - 1;
    double* b = B->data();
    RunOnThreads(parts, [&](int t) {
      const int c0 = split[t], c1 = split[t + 1];
      for (int j = 0; j < n_; ++j) {
        const int a = std::min(prefix[j], c1) - c0;
        if (a <= 0) continue;
        const double* l = ab_.data() + static_cast<size_t>(j) * width_;
        double* rj = b + static_cast<size_t>(j) * k + c0;
        for (int c = 0; c < a; ++c) rj[c] /= l[0];
        const int m = std::min(kd, n_ - 1 - j);
        for (int i = 1; i <= m; ++i) {
          const double li = l[i];
          double* ri = rj + static_cast<size_t>(i) * k;
          for (int c = 0; c < a; ++c) ri[c] -= li * rj[c];
        }
      }
    });
    return true;
  }

  // B <- L^-T B for a row-major B (n x k): row j takes L's column below the diagonal times the rows below it. The
  // columns are split over the threads. False when L has a zero on its diagonal.
  bool BackwardRows(RowMajorMatrix* B, int threads) const {
    const int k = static_cast<int>(B->cols());
    if (n_ == 0 || k == 0) return true;
    if (B->rows() != n_ || !NonZeroDiagonal()) return false;
    const int kd = width_ - 1, parts = std::max(1, std::min(threads, k));
    double* b = B->data();
    RunOnThreads(parts, [&](int t) {
      const int c0 = k * t / parts, a = k * (t + 1) / parts - c0;
      if (a <= 0) return;
      for (int j = n_ - 1; j >= 0; --j) {
        const double* l = ab_.data() + static_cast<size_t>(j) * width_;
        double* rj = b + static_cast<size_t>(j) * k + c0;
        const int m = std::min(kd, n_ - 1 - j);
        for (int i = 1; i <= m; ++i) {
          const double li = l[i];
          const double* ri = rj + static_cast<size_t>(i) * k;
          for (int c = 0; c < a; ++c) rj[c] -= li * ri[c];
        }
        for (int c = 0; c < a; ++c) rj[c] /= l[0];
      }
    });
    return true;
  }

  // B <- A^-1 B.
  bool Solve(Eigen::MatrixXd* B, int threads) const { return Triangular(false, B, threads) && Triangular(true, B, threads); }

 private:
  bool NonZeroDiagonal() const {
    for (int j = 0; j < n_; ++j)
      if (ab_[static_cast<size_t>(j) * width_] == 0.0) return false;
    return true;
  }

  std::vector<double> ab_;
  int n_ = 0, width_ = 1;
  bool factored_ = false;
};

}  // namespace rigcal
