// Tests of the cumulative cubic B-spline on SO(3) x R^3 (models/spline.h) and
// of the full-angle ExpQ / LogQ of core/lie.h that it is built on.
//
// The spline's analytic rates are checked against central finite differences
// (in time) of the spline's own pose:
//   w     = vee(R^T dR/dt)  ~ Log(R(t - h)^T R(t + h)) / (2 h)      (body frame)
//   alpha = dw/dt           ~ (w_fd(t + H) - w_fd(t - H)) / (2 H)
//   v     = dp/dt           ~ (p(t + h) - p(t - h)) / (2 h)
//   a     = d2p/dt2         ~ (p(t + h) - 2 p(t) + p(t - h)) / h^2
#include "rigcal/models/spline.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rigcal/core/lie.h"

namespace rigcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d RandomVector(std::mt19937* rng, double scale) {
  std::uniform_real_distribution<double> d(-scale, scale);
  return Eigen::Vector3d(d(*rng), d(*rng), d(*rng));
}

Eigen::Vector4d ToArray(const Eigen::Quaterniond& q) { return Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()); }

// A spline with random knots: successive knot rotations differ by up to
// `step_rad` per axis, positions are random within +-0.5 m.
PoseSpline RandomSpline(std::mt19937* rng, int num_knots, double t0, double dt, double step_rad) {
  PoseSpline s;
  s.t0 = t0;
  s.dt = dt;
  Eigen::Quaterniond q = ExpQ(RandomVector(rng, kPi));
  for (int k = 0; k < num_knots; ++k) {
    q = (q * ExpQ(RandomVector(rng, step_rad))).normalized();
    s.q.push_back(ToArray(q));
    s.p.push_back(RandomVector(rng, 0.5));
  }
  return s;
}

Eigen::Quaterniond KnotQ(const PoseSpline& s, int k) { return QuatFromArray(s.q[k].data()); }

// Angle between two rotations (rad).
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return LogQ(Eigen::Quaterniond(a.conjugate() * b)).norm();
}

// Body angular velocity by central differences of the pose.
Eigen::Vector3d BodyRateFd(const PoseSpline& s, double t, double h) {
  const Eigen::Quaterniond qm = s.PoseAt(t - h).q, qp = s.PoseAt(t + h).q;
  return LogQ(Eigen::Quaterniond(qm.conjugate() * qp)) / (2.0 * h);
}

SplineSample<double> EvaluateSegment(const PoseSpline& s, int i, double u) {
  const double* qs[4] = {s.q[i].data(), s.q[i + 1].data(), s.q[i + 2].data(), s.q[i + 3].data()};
  const double* ps[4] = {s.p[i].data(), s.p[i + 1].data(), s.p[i + 2].data(), s.p[i + 3].data()};
  SplineSample<double> out;
  EvaluateSplineSegment(qs, ps, u, 1.0 / s.dt, 2, &out);
  return out;
}

// ---------------------------------------------------------------- ExpQ / LogQ

TEST(LieExpLog, ExpQMatchesAngleAxisWithFullAngle) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d phi = RandomVector(&rng, 1.8);
    const Eigen::Quaterniond q = ExpQ(phi);
    const Eigen::Quaterniond ref(Eigen::AngleAxisd(phi.norm(), phi.normalized()));
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_LT((q.coeffs() - ref.coeffs()).norm(), 1e-14) << phi.transpose();
    EXPECT_LT((ExpR(phi) - ref.toRotationMatrix()).norm(), 1e-14);
  }
}

TEST(LieExpLog, LogOfExpIsIdentityBelowPi) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Vector3d phi = RandomVector(&rng, 1.0).normalized();
    phi *= std::uniform_real_distribution<double>(0.0, kPi - 1e-6)(rng);
    const Eigen::Vector3d back = LogQ(ExpQ(phi));
    EXPECT_LT((back - phi).norm(), 1e-12 * std::max(1.0, phi.norm())) << phi.transpose();
    // -q is the same rotation and must give the same vector.
    Eigen::Quaterniond neg = ExpQ(phi);
    neg.coeffs() = -neg.coeffs();
    EXPECT_LT((LogQ(neg) - phi).norm(), 1e-12 * std::max(1.0, phi.norm()));
    // Exp of Log of an arbitrary quaternion gives back the same rotation.
    const Eigen::Quaterniond q = ExpQ(RandomVector(&rng, 3.0));
    EXPECT_LT(AngleBetween(ExpQ(LogQ(q)), q), 1e-12);
  }
}

TEST(LieExpLog, SmallAnglesRoundTripToRelativePrecision) {
  std::mt19937 rng(13);
  // Both sides of the series-expansion switch (|phi| ~ 1e-8) and far below it.
  for (double mag : {1e-3, 1e-6, 2e-8, 1e-8, 5e-9, 1e-10, 1e-14, 1e-300}) {
    const Eigen::Vector3d phi = RandomVector(&rng, 1.0).normalized() * mag;
    const Eigen::Quaterniond q = ExpQ(phi);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_LT((q.vec() - 0.5 * phi).norm(), 1e-12 * mag + mag * mag * mag) << mag;
    EXPECT_LT((LogQ(q) - phi).norm(), 1e-12 * mag) << mag;
  }
  // Exact identity.
  EXPECT_EQ(LogQ(Eigen::Quaterniond::Identity()).norm(), 0.0);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  EXPECT_EQ((ExpQ(zero).coeffs() - Eigen::Quaterniond::Identity().coeffs()).norm(), 0.0);
}

TEST(LieExpLog, LogOfHalfTurnHasAnglePi) {
  std::mt19937 rng(14);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector3d axis = RandomVector(&rng, 1.0).normalized();
    const Eigen::Quaterniond q(0.0, axis.x(), axis.y(), axis.z());  // 180 deg about axis
    const Eigen::Vector3d phi = LogQ(q);
    EXPECT_NEAR(phi.norm(), kPi, 1e-14);
    EXPECT_LT(std::min((phi / kPi - axis).norm(), (phi / kPi + axis).norm()), 1e-14);
    // Just past 180 deg (w < 0): the short way round, angle slightly below pi.
    const Eigen::Quaterniond past(Eigen::AngleAxisd(kPi + 1e-3, axis));
    EXPECT_NEAR(LogQ(past).norm(), kPi - 1e-3, 1e-12);
    EXPECT_LT((LogQ(past) / LogQ(past).norm() + axis).norm(), 1e-12);
  }
}

TEST(LieExpLog, JetDerivativesAtZeroAreFiniteAndCorrect) {
  using J = ceres::Jet<double, 4>;
  // ExpQ at phi = 0: d(x,y,z)/dphi = I/2, dw/dphi = 0.
  const Vec3<J> phi(J(0.0, 0), J(0.0, 1), J(0.0, 2));
  const Quat<J> q = ExpQ(phi);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_TRUE(std::isfinite(q.vec()[r].v[c]));
      EXPECT_NEAR(q.vec()[r].v[c], r == c ? 0.5 : 0.0, 1e-15);
    }
    EXPECT_NEAR(q.w().v[r], 0.0, 1e-15);
  }
  // LogQ at the identity: dphi/d(x,y,z) = 2 I, dphi/dw = 0.
  const Quat<J> id(J(1.0, 3), J(0.0, 0), J(0.0, 1), J(0.0, 2));
  const Vec3<J> l = LogQ(id);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_TRUE(std::isfinite(l[r].v[c]));
      EXPECT_NEAR(l[r].v[c], r == c ? 2.0 : 0.0, 1e-15);
    }
  }
}

TEST(LieExpLog, JetDerivativesMatchCentralDifferences) {
  using J = ceres::Jet<double, 4>;
  std::mt19937 rng(15);
  const double h = 1e-6;
  for (double mag : {2.0, 0.5, 1e-4, 1e-7, 1e-9}) {
    const Eigen::Vector3d phi = RandomVector(&rng, 1.0).normalized() * mag;
    const Vec3<J> pj(J(phi.x(), 0), J(phi.y(), 1), J(phi.z(), 2));
    const Quat<J> qj = ExpQ(pj);
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[c] = h;
      const Eigen::Vector4d fd = (ExpQ(Eigen::Vector3d(phi + dp)).coeffs() - ExpQ(Eigen::Vector3d(phi - dp)).coeffs()) /
                                 (2 * h);
      for (int r = 0; r < 4; ++r) EXPECT_NEAR(qj.coeffs()[r].v[c], fd[r], 1e-8) << mag;
    }
    // LogQ derivative w.r.t. the quaternion's 4 coefficients.
    const Eigen::Quaterniond q = ExpQ(phi);
    const Quat<J> qq(J(q.w(), 3), J(q.x(), 0), J(q.y(), 1), J(q.z(), 2));
    const Vec3<J> lj = LogQ(qq);
    for (int c = 0; c < 4; ++c) {
      Eigen::Vector4d dq = Eigen::Vector4d::Zero();
      dq[c] = h;  // coeffs order (x, y, z, w), jet index 0..3 in the same order
      Eigen::Quaterniond qp(q), qm(q);
      qp.coeffs() += dq;
      qm.coeffs() -= dq;
      const Eigen::Vector3d fd = (LogQ(qp) - LogQ(qm)) / (2 * h);
      for (int r = 0; r < 3; ++r) EXPECT_NEAR(lj[r].v[c], fd[r], 1e-7) << mag;
    }
  }
}

// ---------------------------------------------------------------- spline

TEST(PoseSpline, ConstantKnotsGiveConstantPoseWithZeroRates) {
  std::mt19937 rng(21);
  PoseSpline s;
  s.t0 = 5.0;
  s.dt = 0.2;
  const Eigen::Quaterniond q = ExpQ(RandomVector(&rng, 2.0));
  const Eigen::Vector3d p = RandomVector(&rng, 1.0);
  for (int k = 0; k < 7; ++k) {
    s.q.push_back(ToArray(q));
    s.p.push_back(p);
  }
  for (double t = s.t0; t <= s.t_end(); t += 0.037) {
    const auto e = s.Evaluate(t);
    EXPECT_LT(AngleBetween(e.q, q), 1e-14);
    EXPECT_LT((e.p - p).norm(), 1e-14);
    EXPECT_LT(e.v.norm(), 1e-14);
    EXPECT_LT(e.a.norm(), 1e-14);
    EXPECT_LT(e.w.norm(), 1e-14);
    EXPECT_LT(e.alpha.norm(), 1e-14);
  }
}

TEST(PoseSpline, UniformStraightLineGivesConstantVelocity) {
  std::mt19937 rng(22);
  PoseSpline s;
  s.t0 = -1.0;
  s.dt = 0.05;
  const Eigen::Vector3d p0 = RandomVector(&rng, 1.0), step = RandomVector(&rng, 0.01);
  const Eigen::Vector3d phi_step = RandomVector(&rng, 0.05);  // rotation about a fixed axis
  const Eigen::Quaterniond q0 = ExpQ(RandomVector(&rng, 2.0));
  for (int k = 0; k < 9; ++k) {
    s.q.push_back(ToArray(q0 * ExpQ(Eigen::Vector3d(k * phi_step))));
    s.p.push_back(p0 + k * step);
  }
  for (double t = s.t0; t < s.t_end(); t += 0.0071) {
    const auto e = s.Evaluate(t);
    // Knot k sits at t0 + (k - 1) dt: p(t) = p0 + ((t - t0)/dt + 1) step.
    const double k = (t - s.t0) / s.dt + 1.0;
    EXPECT_LT((e.p - (p0 + k * step)).norm(), 1e-14);
    EXPECT_LT((e.v - step / s.dt).norm(), 1e-12);
    EXPECT_LT(e.a.norm(), 1e-10);
    EXPECT_LT(AngleBetween(e.q, q0 * ExpQ(Eigen::Vector3d(k * phi_step))), 1e-13);
    EXPECT_LT((e.w - phi_step / s.dt).norm(), 1e-12);
    EXPECT_LT(e.alpha.norm(), 1e-10);
  }
}

// Side of a finite-difference stencil of half-width `reach` around t: 0 when
// it stays inside one segment (central differences), otherwise +1 / -1 for a
// one-sided stencil into the segment on t's side of the boundary (the second
// derivatives' central stencils would straddle the jump of the third
// derivative there and lose an order of accuracy).
int StencilSide(const PoseSpline& s, double t, double reach) {
  for (int i = 1; i < s.num_segments(); ++i) {
    const double b = s.t0 + i * s.dt;
    if (std::abs(t - b) < reach) return t >= b ? 1 : -1;
  }
  return 0;
}

TEST(PoseSpline, RatesAgreeWithFiniteDifferencesOfThePose) {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 5; ++trial) {
    const PoseSpline s = RandomSpline(&rng, 10, 1.0 + trial, 0.1, 0.4);
    const double h = 1e-5, H = 3e-4, ha = 1e-3;
    std::uniform_real_distribution<double> ut(s.t0 + 3 * ha, s.t_end() - 3 * ha);
    std::vector<double> times;
    for (int i = 0; i < 20; ++i) times.push_back(ut(rng));
    // At and next to segment boundaries.
    for (int i = 1; i < s.num_segments(); ++i) {
      for (double d : {0.0, 3e-6, -3e-6, 2e-4, -2e-4}) times.push_back(s.t0 + i * s.dt + d);
    }
    for (double t : times) {
      const auto e = s.Evaluate(t);
      // First derivatives: central differences, also across a boundary (the spline is C2).
      const Eigen::Vector3d w_fd = BodyRateFd(s, t, h);
      const Eigen::Vector3d v_fd = (s.PoseAt(t + h).p - s.PoseAt(t - h).p) / (2 * h);
      EXPECT_LT((e.w - w_fd).norm(), 1e-7 * (1.0 + e.w.norm())) << "t=" << t;
      EXPECT_LT((e.v - v_fd).norm(), 1e-7 * (1.0 + e.v.norm())) << "t=" << t;
      // Second derivatives: central, or one-sided (second order) next to a boundary.
      Eigen::Vector3d alpha_fd, a_fd;
      const int side_w = StencilSide(s, t, 2 * H + h), side_p = StencilSide(s, t, 3 * ha);
      if (side_w == 0) {
        alpha_fd = (BodyRateFd(s, t + H, h) - BodyRateFd(s, t - H, h)) / (2 * H);
      } else {
        const double g = side_w * H;
        alpha_fd = (-3.0 * BodyRateFd(s, t, h) + 4.0 * BodyRateFd(s, t + g, h) - BodyRateFd(s, t + 2 * g, h)) / (2 * g);
      }
      if (side_p == 0) {
        a_fd = (s.PoseAt(t + ha).p - 2.0 * s.PoseAt(t).p + s.PoseAt(t - ha).p) / (ha * ha);
      } else {
        const double g = side_p * ha;
        a_fd = (2.0 * s.PoseAt(t).p - 5.0 * s.PoseAt(t + g).p + 4.0 * s.PoseAt(t + 2 * g).p - s.PoseAt(t + 3 * g).p) /
               (g * g);
      }
      EXPECT_LT((e.alpha - alpha_fd).norm(), 1e-4 * (1.0 + e.alpha.norm())) << "t=" << t << " side " << side_w;
      EXPECT_LT((e.a - a_fd).norm(), 1e-6 * (1.0 + e.a.norm())) << "t=" << t << " side " << side_p;
      // The rates are not trivially zero for these knots.
      EXPECT_GT(e.w.norm(), 1e-2);
      EXPECT_GT(e.alpha.norm(), 1e-2);
      // The pose itself is unit and the evaluation with derivatives = 0 gives the same pose.
      EXPECT_NEAR(e.q.norm(), 1.0, 1e-14);
      const auto e0 = s.Evaluate(t, 0);
      EXPECT_LT(AngleBetween(e0.q, e.q), 1e-15);
      EXPECT_LT((e0.p - e.p).norm(), 1e-15);
    }
  }
}

TEST(PoseSpline, AlphaAgreesWithFiniteDifferenceOfAnalyticRate) {
  // A tighter check of the angular-acceleration recursion (its cross term).
  std::mt19937 rng(24);
  for (int trial = 0; trial < 5; ++trial) {
    const PoseSpline s = RandomSpline(&rng, 8, 0.0, 0.05, 0.6);
    std::uniform_real_distribution<double> ut(s.t0 + 0.01, s.t_end() - 0.01);
    for (int i = 0; i < 20; ++i) {
      const double t = ut(rng), h = 1e-6;
      const Eigen::Vector3d fd = (s.Evaluate(t + h).w - s.Evaluate(t - h).w) / (2 * h);
      const Eigen::Vector3d afd = (s.Evaluate(t + h).v - s.Evaluate(t - h).v) / (2 * h);
      const auto e = s.Evaluate(t);
      EXPECT_LT((e.alpha - fd).norm(), 1e-7 * (1.0 + e.alpha.norm()));
      EXPECT_LT((e.a - afd).norm(), 1e-7 * (1.0 + e.a.norm()));
      EXPECT_GT(e.alpha.norm(), 1e-1);
    }
  }
}

TEST(PoseSpline, PoseVelocityAndAccelerationAreContinuousAtSegmentBoundaries) {
  std::mt19937 rng(25);
  for (int trial = 0; trial < 5; ++trial) {
    const PoseSpline s = RandomSpline(&rng, 9, 0.3, 0.1, 0.5);
    for (int i = 0; i + 1 < s.num_segments(); ++i) {
      const auto left = EvaluateSegment(s, i, 1.0);
      const auto right = EvaluateSegment(s, i + 1, 0.0);
      EXPECT_LT(AngleBetween(left.q, right.q), 1e-13) << i;
      EXPECT_LT((left.p - right.p).norm(), 1e-13) << i;
      EXPECT_LT((left.v - right.v).norm(), 1e-12) << i;
      EXPECT_LT((left.a - right.a).norm(), 1e-10) << i;
      EXPECT_LT((left.w - right.w).norm(), 1e-12) << i;
      EXPECT_LT((left.alpha - right.alpha).norm(), 1e-10) << i;
    }
  }
}

TEST(PoseSpline, LocateFindsSegmentAtBoundariesAndRejectsOutside) {
  PoseSpline s;
  s.t0 = 10.0;
  s.dt = 0.25;
  for (int k = 0; k < 6; ++k) {  // 3 segments: [10, 10.75]
    s.q.push_back(Eigen::Vector4d(0, 0, 0, 1));
    s.p.push_back(Eigen::Vector3d::Zero());
  }
  ASSERT_EQ(s.num_segments(), 3);
  EXPECT_DOUBLE_EQ(s.t_end(), 10.75);
  int i = -1;
  double u = -1.0;
  ASSERT_TRUE(s.Locate(10.0, &i, &u));
  EXPECT_EQ(i, 0);
  EXPECT_DOUBLE_EQ(u, 0.0);
  ASSERT_TRUE(s.Locate(10.25, &i, &u));
  EXPECT_EQ(i, 1);
  EXPECT_NEAR(u, 0.0, 1e-12);
  ASSERT_TRUE(s.Locate(10.5, &i, &u));
  EXPECT_EQ(i, 2);
  EXPECT_NEAR(u, 0.0, 1e-12);
  ASSERT_TRUE(s.Locate(10.625, &i, &u));
  EXPECT_EQ(i, 2);
  EXPECT_NEAR(u, 0.5, 1e-12);
  // t_end belongs to the last segment with u = 1.
  ASSERT_TRUE(s.Locate(10.75, &i, &u));
  EXPECT_EQ(i, 2);
  EXPECT_NEAR(u, 1.0, 1e-12);
  EXPECT_FALSE(s.Locate(9.999, &i, &u));
  EXPECT_FALSE(s.Locate(10.0 - 1e-12, &i, &u));
  EXPECT_FALSE(s.Locate(10.76, &i, &u));
  EXPECT_FALSE(s.Locate(11.5, &i, &u));
  EXPECT_FALSE(s.Locate(-1e9, &i, &u));
  // Locate and EvaluateSplineSegment agree with Evaluate everywhere inside.
  std::mt19937 rng(26);
  const PoseSpline r = RandomSpline(&rng, 6, 10.0, 0.25, 0.4);
  for (double t = 10.0; t <= 10.75; t += 0.0625) {
    ASSERT_TRUE(r.Locate(t, &i, &u)) << t;
    EXPECT_GE(u, 0.0);
    EXPECT_LE(u, 1.0 + 1e-12);
    EXPECT_NEAR(r.t0 + (i + u) * r.dt, t, 1e-12);
    const auto a = EvaluateSegment(r, i, u);
    const auto b = r.Evaluate(t);
    EXPECT_LT(AngleBetween(a.q, b.q), 1e-15);
    EXPECT_LT((a.w - b.w).norm(), 1e-15);
  }
}

TEST(PoseSpline, JetEvaluationMatchesDoubleAndDifferentiatesInU) {
  using J = ceres::Jet<double, 1>;
  std::mt19937 rng(27);
  for (int trial = 0; trial < 5; ++trial) {
    const PoseSpline s = RandomSpline(&rng, 4, 0.0, 0.1, 0.5);
    J qj[4][4], pj[4][3];
    const J* qs[4];
    const J* ps[4];
    for (int k = 0; k < 4; ++k) {
      for (int c = 0; c < 4; ++c) qj[k][c] = J(s.q[k][c]);
      for (int c = 0; c < 3; ++c) pj[k][c] = J(s.p[k][c]);
      qs[k] = qj[k];
      ps[k] = pj[k];
    }
    for (double u : {0.0, 0.13, 0.5, 0.77, 1.0}) {
      SplineSample<J> sj;
      EvaluateSplineSegment(qs, ps, J(u, 0), 1.0 / s.dt, 2, &sj);
      const auto sd = EvaluateSegment(s, 0, u);
      for (int c = 0; c < 4; ++c) EXPECT_NEAR(sj.q.coeffs()[c].a, sd.q.coeffs()[c], 1e-15);
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(sj.p[c].a, sd.p[c], 1e-15);
        EXPECT_NEAR(sj.v[c].a, sd.v[c], 1e-13);
        EXPECT_NEAR(sj.a[c].a, sd.a[c], 1e-11);
        EXPECT_NEAR(sj.w[c].a, sd.w[c], 1e-13);
        EXPECT_NEAR(sj.alpha[c].a, sd.alpha[c], 1e-11);
        // d/du = dt d/dt.
        EXPECT_NEAR(sj.p[c].v[0], sd.v[c] * s.dt, 1e-13);
        EXPECT_NEAR(sj.v[c].v[0], sd.a[c] * s.dt, 1e-11);
        EXPECT_NEAR(sj.w[c].v[0], sd.alpha[c] * s.dt, 1e-11);
      }
      // q^-1 dq/du = (0, w dt / 2).
      Eigen::Quaterniond dq;
      dq.coeffs() << sj.q.x().v[0], sj.q.y().v[0], sj.q.z().v[0], sj.q.w().v[0];
      const Eigen::Quaterniond body = sd.q.conjugate() * dq;
      EXPECT_LT((body.vec() - 0.5 * s.dt * sd.w).norm(), 1e-13);
      EXPECT_NEAR(body.w(), 0.0, 1e-13);
    }
  }
}

}  // namespace
}  // namespace rigcal
