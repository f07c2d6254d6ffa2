// The band Cholesky of the problem layer (src/problem/band_cholesky.h) against Eigen's dense factorisation of the
// same matrix: the factor, and both triangular solves with several right-hand sides on one thread and on three, in
// column-major form (Triangular) and row-major (ForwardPrefix, whose right-hand sides are zero above a row of their
// own, and BackwardRows).
#include "band_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

namespace rigcal {
namespace {

TEST(BandCholesky, TriangularSolvesAreTheDenseFactorsSolves) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (const auto& [n, width, k] : {std::tuple{1, 1, 1}, std::tuple{50, 4, 3}, std::tuple{300, 13, 7},
                                     std::tuple{40, 60, 5}}) {
    // A = G G^T + n I with G banded: positive definite, band width `width` (entries beyond it zero).
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = std::max(0, i - (width - 1) / 2); j <= i; ++j) G(i, j) = n01(rng);
    Eigen::MatrixXd A = G * G.transpose() + n * Eigen::MatrixXd::Identity(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (std::abs(i - j) >= width) A(i, j) = 0.0;
    std::vector<double> band(static_cast<size_t>(n) * width, 0.0);
    for (int c = 0; c < n; ++c)
      for (int off = 0; off < width && c + off < n; ++off) band[static_cast<size_t>(c) * width + off] = A(c + off, c);
    BandCholesky chol;
    ASSERT_TRUE(chol.Factor(band, nullptr, n, width));
    const Eigen::MatrixXd L = A.llt().matrixL();
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, k);
    const Eigen::MatrixXd fwd = L.triangularView<Eigen::Lower>().solve(B);
    const Eigen::MatrixXd bwd = L.transpose().triangularView<Eigen::Upper>().solve(B);
    for (int threads : {1, 3}) {
      Eigen::MatrixXd X = B;
      ASSERT_TRUE(chol.Triangular(false, &X, threads));
      EXPECT_LT((X - fwd).cwiseAbs().maxCoeff(), 1e-12 * (1 + fwd.cwiseAbs().maxCoeff())) << n << " " << threads;
      X = B;
      ASSERT_TRUE(chol.Triangular(true, &X, threads));
      EXPECT_LT((X - bwd).cwiseAbs().maxCoeff(), 1e-12 * (1 + bwd.cwiseAbs().maxCoeff())) << n << " " << threads;
      X = B;
      ASSERT_TRUE(chol.Solve(&X, threads));
      EXPECT_LT((A * X - B).cwiseAbs().maxCoeff(), 1e-10) << n << " " << threads;
      RowMajorMatrix R = B;
      ASSERT_TRUE(chol.BackwardRows(&R, threads));
      EXPECT_LT((R - bwd).cwiseAbs().maxCoeff(), 1e-12 * (1 + bwd.cwiseAbs().maxCoeff())) << n << " " << threads;
    }
    // Right-hand sides zero above their first rows (sorted; one column zero throughout): ForwardPrefix gives the
    // dense forward solve, zeros where they were and the solution below.
    std::vector<int> first(k);
    for (int c = 0; c < k; ++c) first[c] = c + 1 == k ? n : (n * c) / (k + 1);
    Eigen::MatrixXd Bp = B;
    for (int c = 0; c < k; ++c) Bp.col(c).head(first[c]).setZero();
    std::vector<int> prefix(n, 0);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < k; ++c) prefix[r] += first[c] <= r;
    const Eigen::MatrixXd fwdp = L.triangularView<Eigen::Lower>().solve(Bp);
    for (int threads : {1, 2, 3}) {
      RowMajorMatrix R = Bp;
      ASSERT_TRUE(chol.ForwardPrefix(&R, prefix, threads));
      EXPECT_LT((R - fwdp).cwiseAbs().maxCoeff(), 1e-12 * (1 + fwdp.cwiseAbs().maxCoeff())) << n << " " << threads;
      for (int c = 0; c < k; ++c) EXPECT_TRUE(R.col(c).head(first[c]).isZero(0.0)) << n << " " << c;
    }
  }
  // Not positive definite: refused.
  std::vector<double> bad = {1.0, 2.0, 1.0, 0.0};  // [[1, 2], [2, 1]] in band form, width 2
  BandCholesky chol;
  EXPECT_FALSE(chol.Factor(bad, nullptr, 2, 2));
}

}  // namespace
}  // namespace rigcal
