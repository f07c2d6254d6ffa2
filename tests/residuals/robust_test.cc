// Tests of RobustLoss (residuals/robust.h): the rescaled vector r' = sqrt(rho(s)/s) r
// has |r'|^2 = rho(s) with s = |r|^2,
//   huber:  rho = s (s <= c^2),  2 c sqrt(s) - c^2 (s > c^2)
//   cauchy: rho = c^2 log(1 + s / c^2)
// and keeps the direction of r.
#include "rigcal/residuals/robust.h"

#include <ceres/jet.h>
#include <ceres/loss_function.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>

namespace rigcal {
namespace {

Eigen::VectorXd RandomResidual(std::mt19937* rng, int n, double norm) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd r(n);
  for (int i = 0; i < n; ++i) r[i] = g(*rng);
  return r.normalized() * norm;
}

double HuberRho(double s, double c) { return s <= c * c ? s : 2.0 * c * std::sqrt(s) - c * c; }
double CauchyRho(double s, double c) { return c * c * std::log1p(s / (c * c)); }

TEST(RobustLoss, SquaredNormOfRescaledVectorIsRho) {
  std::mt19937 rng(51);
  std::uniform_real_distribution<double> norm(0.0, 30.0);
  for (double c : {1.0, 3.0, 5.5}) {
    for (int n : {1, 2, 3}) {
      for (int trial = 0; trial < 50; ++trial) {
        const Eigen::VectorXd r = RandomResidual(&rng, n, norm(rng));
        const double s = r.squaredNorm();
        for (LossType type : {LossType::kHuber, LossType::kCauchy}) {
          const RobustLoss loss{type, c};
          Eigen::VectorXd out = r;
          loss.Apply(out.data(), n);
          const double rho = type == LossType::kHuber ? HuberRho(s, c) : CauchyRho(s, c);
          EXPECT_NEAR(out.squaredNorm(), rho, 1e-12 * (1 + rho)) << LossName(type) << " s=" << s;
          // Same direction, never longer.
          if (s > 0) EXPECT_NEAR(out.normalized().dot(r.normalized()), 1.0, 1e-12);
          EXPECT_LE(out.norm(), r.norm() * (1 + 1e-15));
        }
      }
    }
  }
}

TEST(RobustLoss, RhoAgreesWithCeresLossFunctions) {
  // Ceres' HuberLoss(a) and CauchyLoss(b) compute the same rho(s) with a = b = c.
  const double c = 2.5;
  const ceres::HuberLoss huber(c);
  const ceres::CauchyLoss cauchy(c);
  for (double s : {0.0, 0.5, 6.0, 6.25, 7.0, 100.0, 1e4}) {
    double rho[3];
    Eigen::Vector2d r(std::sqrt(s), 0.0);
    RobustLoss{LossType::kHuber, c}.Apply(r.data(), 2);
    huber.Evaluate(s, rho);
    EXPECT_NEAR(r.squaredNorm(), rho[0], 1e-12 * (1 + s)) << s;
    r = Eigen::Vector2d(0.0, -std::sqrt(s));
    RobustLoss{LossType::kCauchy, c}.Apply(r.data(), 2);
    cauchy.Evaluate(s, rho);
    EXPECT_NEAR(r.squaredNorm(), rho[0], 1e-12 * (1 + s)) << s;
  }
}

TEST(RobustLoss, InliersAndNoLossAreLeftUnchanged) {
  std::mt19937 rng(52);
  const RobustLoss huber{LossType::kHuber, 3.0};
  const RobustLoss none{LossType::kNone, 3.0};
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd inlier = RandomResidual(&rng, 3, 2.999);
    Eigen::VectorXd out = inlier;
    huber.Apply(out.data(), 3);
    EXPECT_EQ(out, inlier);  // bitwise: r' = r exactly for Huber inliers
    const Eigen::VectorXd big = RandomResidual(&rng, 3, 1e3);
    out = big;
    none.Apply(out.data(), 3);
    EXPECT_EQ(out, big);
  }
  // Zero stays zero (no 0/0).
  for (LossType type : {LossType::kHuber, LossType::kCauchy, LossType::kNone}) {
    double z[2] = {0.0, 0.0};
    RobustLoss{type, 3.0}.Apply(z, 2);
    EXPECT_EQ(z[0], 0.0);
    EXPECT_EQ(z[1], 0.0);
  }
}

TEST(RobustLoss, IsOutlierBeyondScaleSquared) {
  const RobustLoss huber{LossType::kHuber, 3.0};
  const RobustLoss cauchy{LossType::kCauchy, 2.0};
  const RobustLoss none{LossType::kNone, 3.0};
  EXPECT_FALSE(huber.IsOutlier(8.99));
  EXPECT_FALSE(huber.IsOutlier(9.0));
  EXPECT_TRUE(huber.IsOutlier(9.01));
  EXPECT_FALSE(cauchy.IsOutlier(3.9));
  EXPECT_TRUE(cauchy.IsOutlier(4.1));
  EXPECT_FALSE(none.IsOutlier(1e12));
  EXPECT_STREQ(LossName(LossType::kHuber), "huber");
  EXPECT_STREQ(LossName(LossType::kCauchy), "cauchy");
  EXPECT_STREQ(LossName(LossType::kNone), "none");
}

TEST(RobustLoss, JetDerivativeMatchesCentralDifferences) {
  using J = ceres::Jet<double, 3>;
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> norm(0.1, 20.0);
  for (LossType type : {LossType::kHuber, LossType::kCauchy}) {
    const RobustLoss loss{type, 3.0};
    for (int trial = 0; trial < 30; ++trial) {
      const Eigen::VectorXd r = RandomResidual(&rng, 3, norm(rng));
      if (std::abs(r.norm() - 3.0) < 1e-3) continue;  // Huber's kink
      J rj[3] = {J(r[0], 0), J(r[1], 1), J(r[2], 2)};
      loss.Apply(rj, 3);
      for (int c = 0; c < 3; ++c) {
        const double h = 1e-6;
        Eigen::VectorXd rp = r, rm = r;
        rp[c] += h;
        rm[c] -= h;
        loss.Apply(rp.data(), 3);
        loss.Apply(rm.data(), 3);
        const Eigen::VectorXd fd = (rp - rm) / (2 * h);
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(rj[i].v[c], fd[i], 1e-7) << LossName(type);
      }
    }
  }
}

}  // namespace
}  // namespace rigcal
