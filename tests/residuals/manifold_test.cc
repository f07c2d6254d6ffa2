// Tests of LeftQuaternionManifold (residuals/manifolds.h): Ceres' manifold
// invariants, and the full-angle left perturbation Plus(q, phi) = Exp(phi) * q.
#include "rigcal/residuals/manifolds.h"

#include <ceres/manifold.h>
#include <ceres/manifold_test_utils.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "rigcal/core/lie.h"

namespace rigcal {
namespace {

using ceres::Vector;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTolerance = 1e-9;

Eigen::Vector3d RandomDirection(std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(*rng), n(*rng), n(*rng)).normalized();
}

Vector AsVector(const Eigen::Quaterniond& q) {
  Vector v(4);
  v << q.x(), q.y(), q.z(), q.w();
  return v;
}

Eigen::Quaterniond RandomQuaternion(std::mt19937* rng) {
  std::uniform_real_distribution<double> a(0.0, kPi);
  return ExpQ(Eigen::Vector3d(RandomDirection(rng) * a(*rng)));
}

// Checks the invariants at x with tangent step delta and a second point y.
// The tangent chart of a rotation manifold covers rotations up to pi: y is
// taken as Exp(eps) * x with |eps| < pi, in the quaternion hemisphere that
// Plus(x, Minus(y, x)) reproduces (q and -q are the same rotation; see
// MinusIsBlindToQuaternionSign for the other hemisphere).
void CheckInvariants(const Eigen::Quaterniond& qx, const Eigen::Vector3d& d, const Eigen::Vector3d& eps) {
  using namespace ceres;  // NOLINT: the invariant matchers live in namespace ceres
  const LeftQuaternionManifold manifold;
  const Vector x = AsVector(qx);
  const Vector delta = d;
  const Vector y = AsVector((ExpQ(eps) * qx).normalized());
  EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, kTolerance);
}

TEST(LeftQuaternionManifold, InvariantsHoldAtRandomPointsAndDeltas) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> mag(0.0, kPi - 0.05);
  for (int trial = 0; trial < 20; ++trial) {
    CheckInvariants(RandomQuaternion(&rng), RandomDirection(&rng) * mag(rng), RandomDirection(&rng) * mag(rng));
  }
}

TEST(LeftQuaternionManifold, InvariantsHoldAtSpecialPointsAndSmallOrLargeDeltas) {
  std::mt19937 rng(42);
  const std::vector<Eigen::Quaterniond> points = {
      Eigen::Quaterniond::Identity(),
      Eigen::Quaterniond(0, 1, 0, 0),                              // 180 deg about x (w = 0)
      Eigen::Quaterniond(-1, 0, 0, 0),                             // identity with w < 0
      Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, 2, 3).normalized())),
  };
  for (const auto& q : points) {
    // The invariants compare relative to |delta|; the stored quaternion has
    // absolute rounding ~1e-16, so |delta| below ~1e-6 is checked separately.
    for (double m : {0.0, 1e-5, 1e-3, 0.5, 3.0}) {
      CheckInvariants(q, RandomDirection(&rng) * m, RandomDirection(&rng) * (m + 0.1));
    }
  }
}

TEST(LeftQuaternionManifold, TinyDeltasRoundTripToMachinePrecision) {
  std::mt19937 rng(45);
  const LeftQuaternionManifold manifold;
  for (int trial = 0; trial < 20; ++trial) {
    const Vector x = AsVector(RandomQuaternion(&rng));
    for (double m : {1e-8, 1e-10, 1e-12, 1e-15}) {
      const Eigen::Vector3d d = RandomDirection(&rng) * m;
      double xp[4], back[3];
      ASSERT_TRUE(manifold.Plus(x.data(), d.data(), xp));
      ASSERT_TRUE(manifold.Minus(xp, x.data(), back));
      EXPECT_LT((Eigen::Vector3d(back[0], back[1], back[2]) - d).norm(), 2e-15) << m;
    }
  }
}

TEST(LeftQuaternionManifold, PlusIsFullAngleLeftPerturbation) {
  std::mt19937 rng(43);
  const LeftQuaternionManifold manifold;
  std::uniform_real_distribution<double> mag(1e-6, kPi - 1e-3);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Quaterniond q = RandomQuaternion(&rng);
    const Eigen::Vector3d phi = RandomDirection(&rng) * mag(rng);
    const Vector x = AsVector(q);
    double out[4];
    ASSERT_TRUE(manifold.Plus(x.data(), phi.data(), out));
    const Eigen::Quaterniond r = QuatFromArray(out);
    // Plus(q, phi) == Exp(phi) * q, with Exp written here from the angle-axis form.
    const Eigen::Quaterniond expected = Eigen::AngleAxisd(phi.norm(), phi.normalized()) * q;
    EXPECT_LT((r.coeffs() - expected.coeffs()).norm(), 1e-14);
    EXPECT_LT((r.coeffs() - (ExpQ(phi) * q).coeffs()).norm(), 1e-14);
    // The rotation from q to Plus(q, phi), in frame a (left): angle |phi| about phi.
    const Eigen::AngleAxisd aa(r * q.conjugate());
    EXPECT_NEAR(aa.angle(), phi.norm(), 1e-12);
    EXPECT_LT((aa.axis() - phi.normalized()).norm(), 1e-9);
    // Unit norm is kept.
    EXPECT_NEAR(r.norm(), 1.0, 1e-15);
  }
  // Contrast: Ceres' own EigenQuaternionManifold rotates by twice |delta|.
  const ceres::EigenQuaternionManifold ceres_manifold;
  const Eigen::Vector3d phi(0.1, 0.0, 0.0);
  double out_ceres[4], out_ours[4];
  const Vector id = AsVector(Eigen::Quaterniond::Identity());
  ceres_manifold.Plus(id.data(), phi.data(), out_ceres);
  manifold.Plus(id.data(), phi.data(), out_ours);
  EXPECT_NEAR(Eigen::AngleAxisd(QuatFromArray(out_ceres)).angle(), 0.2, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(QuatFromArray(out_ours)).angle(), 0.1, 1e-12);
}

TEST(LeftQuaternionManifold, MinusIsBlindToQuaternionSignAndInvertsPlus) {
  std::mt19937 rng(44);
  const LeftQuaternionManifold manifold;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Quaterniond qx = RandomQuaternion(&rng), qy = RandomQuaternion(&rng);
    Vector x = AsVector(qx), y = AsVector(qy), y_neg = -AsVector(qy);
    double d1[3], d2[3];
    ASSERT_TRUE(manifold.Minus(y.data(), x.data(), d1));
    ASSERT_TRUE(manifold.Minus(y_neg.data(), x.data(), d2));
    EXPECT_LT((Eigen::Vector3d(d1[0], d1[1], d1[2]) - Eigen::Vector3d(d2[0], d2[1], d2[2])).norm(), 1e-12);
    EXPECT_LE(Eigen::Vector3d(d1[0], d1[1], d1[2]).norm(), kPi + 1e-12);
    // Plus(x, Minus(y, x)) is the same rotation as y (either sign).
    double back[4];
    ASSERT_TRUE(manifold.Plus(x.data(), d1, back));
    EXPECT_LT(RotationErrorLeft(qy, QuatFromArray(back)).norm(), 1e-12);
    // Minus is the full-angle left error of core/lie.h.
    EXPECT_LT((Eigen::Vector3d(d1[0], d1[1], d1[2]) - RotationErrorLeft(qy, qx)).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace rigcal
