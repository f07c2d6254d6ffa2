// The Cholesky factor of a symmetric positive definite band matrix by LAPACK (dpbtrf), and solves with it (dtbtrs)
// whose right-hand sides are split over threads. Storage: LAPACK's lower band form, the entry (row, col), col <= row
// < col + width, at band[col * width + (row - col)] (information.h's NormalEquations::band).
// Internal to the problem layer (information.cc, lm.cc).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <utility>
#include <vector>

#include "parallel.h"

extern "C" {
void dpbtrf_(const char* uplo, const int* n, const int* kd, double* ab, const int* ldab, int* info);
void dtbtrs_(const char* uplo, const char* trans, const char* diag, const int* n, const int* kd, const int* nrhs,
             const double* ab, const int* ldab, double* b, const int* ldb, int* info);
}

namespace rigcal {

class BandCholesky {
 public:
  // Factors the band in place (taken by value); false when the matrix is not positive definite.
  bool Factor(std::vector<double> band, int n, int width) {
    ab_ = std::move(band);
    n_ = n;
    width_ = width;
    const int kd = width - 1;
    int info = 0;
    if (n > 0) dpbtrf_("L", &n_, &kd, ab_.data(), &width_, &info);
    factored_ = info == 0;
    return factored_;
  }
  bool factored() const { return factored_; }

  // B <- L^-1 B (trans false) or L^-T B (trans true), B n x k; false on a LAPACK error.
  bool Triangular(bool trans, Eigen::MatrixXd* B, int threads) const {
    const int k = static_cast<int>(B->cols());
    if (n_ == 0 || k == 0) return true;
    const int kd = width_ - 1, parts = std::max(1, std::min(threads, k));
    std::vector<int> infos(parts, 0);
    RunOnThreads(parts, [&](int t) {
      const int c0 = k * t / parts, c1 = k * (t + 1) / parts, cols = c1 - c0;
      if (cols > 0)
        dtbtrs_("L", trans ? "T" : "N", "N", &n_, &kd, &cols, ab_.data(), &width_,
                B->data() + static_cast<size_t>(c0) * n_, &n_, &infos[t]);
    });
    for (int i : infos)
      if (i != 0) return false;
    return true;
  }

  // B <- A^-1 B.
  bool Solve(Eigen::MatrixXd* B, int threads) const { return Triangular(false, B, threads) && Triangular(true, B, threads); }

 private:
  std::vector<double> ab_;
  int n_ = 0, width_ = 1;
  bool factored_ = false;
};

}  // namespace rigcal
