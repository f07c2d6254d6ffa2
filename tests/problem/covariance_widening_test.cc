// WidenAlongInformation (include/rigcal/problem/covariance_widening.h): known values, the information it stands
// for, and the property the row-and-column scaling it replaced did not have (no combination becomes more certain).
#include "rigcal/problem/covariance_widening.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

namespace rigcal {
namespace {

TEST(CovarianceWidening, KnownValuesOfATwoParameterCovariance) {
  Eigen::MatrixXd C(2, 2);
  C << 1.0, 0.99, 0.99, 1.0;
  ASSERT_TRUE(WidenAlongInformation(&C, 0, 4.0));
  // beta = (4 - 1) / 1^2 = 3, u = (1, 0.99): C' = C + 3 u u^T.
  EXPECT_DOUBLE_EQ(C(0, 0), 4.0);
  EXPECT_DOUBLE_EQ(C(0, 1), 0.99 + 3.0 * 0.99);
  EXPECT_DOUBLE_EQ(C(1, 0), C(0, 1));
  EXPECT_DOUBLE_EQ(C(1, 1), 1.0 + 3.0 * 0.99 * 0.99);
  // The correlation grows (information removed along parameter 0 only): 3.96 / sqrt(4 * 3.9403).
  EXPECT_NEAR(C(0, 1) / std::sqrt(C(0, 0) * C(1, 1)), 3.96 / std::sqrt(4.0 * 3.9403), 1e-15);
}

TEST(CovarianceWidening, ATargetAtOrBelowTheVarianceOrAZeroVarianceChangesNothing) {
  Eigen::MatrixXd C(2, 2);
  C << 2.0, 0.5, 0.5, 1.0;
  const Eigen::MatrixXd before = C;
  EXPECT_FALSE(WidenAlongInformation(&C, 0, 2.0));
  EXPECT_FALSE(WidenAlongInformation(&C, 0, 1.0));
  EXPECT_EQ(C, before);
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_FALSE(WidenAlongInformation(&Z, 1, 5.0));
  EXPECT_EQ(Z, Eigen::MatrixXd::Zero(2, 2));
}

// A covariance with a direction the data pin down: parameters 0 and 1 strongly anti-correlated (the principal
// point against the camera's rotation), the rest random.
Eigen::MatrixXd PinnedCovariance(int n, std::mt19937* rng) {
  std::normal_distribution<double> g;
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = g(*rng);
  Eigen::MatrixXd H = A * A.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(n);
  a[0] = a[1] = 1.0 / std::sqrt(2.0);
  H += 1e5 * a * a.transpose();  // x0 + x1 known to ~3e-3 of the other directions' sigma
  return H.inverse();
}

TEST(CovarianceWidening, IsTheInformationLessAlongTheCoordinateAndNeverNarrowsADirection) {
  std::mt19937 rng(5);
  const int n = 8;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::MatrixXd C0 = PinnedCovariance(n, &rng);
    const int i = trial % n;
    const double v = C0(i, i), target = (1.5 + 0.25 * trial) * v;
    Eigen::MatrixXd C = C0;
    ASSERT_TRUE(WidenAlongInformation(&C, i, target));
    EXPECT_NEAR(C(i, i), target, 1e-12 * target);
    EXPECT_LT((C - C.transpose()).cwiseAbs().maxCoeff(), 1e-15 * C.cwiseAbs().maxCoeff());
    // Sherman-Morrison: C'^-1 = C^-1 - alpha e_i e_i^T, alpha = beta / (1 + beta v), beta = (target - v) / v^2.
    const double beta = (target - v) / (v * v), alpha = beta / (1.0 + beta * v);
    Eigen::MatrixXd expected = C0.inverse();
    expected(i, i) -= alpha;
    const Eigen::MatrixXd got = C.inverse();
    EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-8 * expected.cwiseAbs().maxCoeff()) << "trial " << trial;
    EXPECT_GT(alpha, 0.0);
    EXPECT_LT(alpha, 1.0 / v);  // the information stays positive definite
    // C' - C is positive semidefinite (rank one): no combination of parameters becomes more certain.
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C - C0);
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-12 * es.eigenvalues().cwiseAbs().maxCoeff());
  }
}

// The case the Monte Carlo found: an error that lies along the pinned combination (the estimate right where the
// data pin it down, off where they do not). Its NEES under the widened covariance is at most that under the
// model's; scaling parameter 0's row and column instead makes it many times larger.
TEST(CovarianceWidening, AnErrorAlongAPinnedCombinationIsNotJudgedWorseWhereRowAndColumnScalingWas) {
  std::mt19937 rng(11);
  const int n = 8;
  const Eigen::MatrixXd C0 = PinnedCovariance(n, &rng);
  // A typical error of the model: one draw from N(0, C0).
  const Eigen::LLT<Eigen::MatrixXd> llt(C0);
  std::normal_distribution<double> g;
  Eigen::VectorXd z(n);
  for (int k = 0; k < n; ++k) z[k] = g(rng);
  const Eigen::VectorXd e = llt.matrixL() * z;
  const auto nees = [&e](const Eigen::MatrixXd& C) { return e.dot(C.ldlt().solve(e)); };
  const double f = 1.5;
  Eigen::MatrixXd widened = C0;
  WidenAlongInformation(&widened, 0, f * f * C0(0, 0));
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  d[0] = f;
  const Eigen::MatrixXd scaled = d.asDiagonal() * C0 * d.asDiagonal();
  EXPECT_NEAR(std::sqrt(scaled(0, 0)), std::sqrt(widened(0, 0)), 1e-12);  // the same sigma for parameter 0
  EXPECT_LE(nees(widened), nees(C0) * (1.0 + 1e-9));
  EXPECT_GT(nees(scaled), 10.0 * nees(C0)) << "model " << nees(C0) << " scaled " << nees(scaled);
}

// WidenByLongRunScores on known scores: parameter 0's score is +3 in each of 10 bins (an error that persists),
// parameter 1's alternates +-0.05 (small). With 0 lags M = G G^T, so q_0 = C_00 M_00 = 90 (beyond 1 + 3 sqrt(2 / 10))
// and q_1 = C_11 M_11 = 4 * 0.025 = 0.1; parameter 0 is widened to 90, parameter 1 left. Reported as 2 C (a variance
// factor of 2 applied after the solve), the same scores give q_0 = (C M C)_00 / (2 C_00) = 45, and C_00 becomes 45:
// reported, 90, the sandwich's variance again.
TEST(CovarianceWidening, LongRunScoresWidenTheParameterWhoseScoresPersist) {
  Eigen::MatrixXd G(2, 10);
  for (int b = 0; b < 10; ++b) {
    G(0, b) = 3.0;
    G(1, b) = b % 2 ? 0.05 : -0.05;
  }
  const std::vector<long> rows(10, 4);
  Eigen::MatrixXd C = Eigen::Vector2d(1.0, 4.0).asDiagonal();
  const LongRunWidening w = WidenByLongRunScores(&C, G, rows, 0);
  EXPECT_EQ(w.bins, 10);
  EXPECT_EQ(w.lags, 0);
  EXPECT_NEAR(w.null_se, std::sqrt(0.2), 1e-12);
  EXPECT_NEAR(w.q[0], 90.0, 1e-9);
  EXPECT_NEAR(w.q[1], 0.1, 1e-12);
  ASSERT_EQ(w.flagged.size(), 1u);
  EXPECT_EQ(w.flagged[0].first, 0);
  EXPECT_NEAR(w.flagged[0].second, std::sqrt(90.0), 1e-9);
  EXPECT_NEAR(C(0, 0), 90.0, 1e-9);
  EXPECT_NEAR(C(1, 1), 4.0, 1e-12);
  EXPECT_NEAR(C(0, 1), 0.0, 1e-12);
  Eigen::MatrixXd C2 = Eigen::Vector2d(1.0, 4.0).asDiagonal();
  const LongRunWidening w2 = WidenByLongRunScores(&C2, G, rows, 0, 2.0);
  EXPECT_NEAR(w2.q[0], 45.0, 1e-9);
  EXPECT_NEAR(C2(0, 0), 45.0, 1e-9);
  // Bins without rows do not count, and the lags stop at the bins there are.
  const LongRunWidening w3 = WidenByLongRunScores(&C2, G.leftCols(3), {4, 0, 4}, 9, 2.0);
  EXPECT_EQ(w3.bins, 2);
  EXPECT_EQ(w3.lags, 2);
}

}  // namespace
}  // namespace rigcal
