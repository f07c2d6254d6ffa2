// The pose-only residual (rigcal/residuals/pose_pair_residual.h): known values (constant and linear trajectories) and its
// Jacobian against central differences / ceres::GradientChecker, the clock offset and drift included, also
// across a spline segment boundary.
#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <random>

#include "rigcal/residuals/manifolds.h"
#include "rigcal/residuals/pose_pair_residual.h"

namespace rigcal {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

PoseSpline ConstantSpline(const Pose& T, int knots) {
  PoseSpline sp;
  sp.t0 = 0.0;
  sp.dt = 0.1;
  for (int k = 0; k < knots; ++k) {
    sp.q.emplace_back(T.q.x(), T.q.y(), T.q.z(), T.q.w());
    sp.p.push_back(T.p);
  }
  return sp;
}

// Knots p_k = v * (t0 + (k - 1) dt): the cubic B-spline reproduces p(t) = v t exactly.
PoseSpline LinearSpline(const Eigen::Vector3d& v, int knots) {
  PoseSpline sp = ConstantSpline(Pose(), knots);
  for (int k = 0; k < knots; ++k) sp.p[k] = v * (sp.t0 + (k - 1) * sp.dt);
  return sp;
}

PoseSpline RandomSpline(unsigned seed, int knots) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  PoseSpline sp;
  sp.t0 = 0.0;
  sp.dt = 0.1;
  Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  for (int k = 0; k < knots; ++k) {
    q = ExpQ(Eigen::Vector3d(0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng))) * q;
    sp.q.emplace_back(q.x(), q.y(), q.z(), q.w());
    sp.p.emplace_back(u(rng), u(rng), u(rng));
  }
  return sp;
}

struct Params {
  double q_tc[4], p_tc[3], q_bt[4], p_bt[3], offset[1], drift[1];
  Params(const Pose& tc, const Pose& bt, double off, double dr) {
    Set(tc, q_tc, p_tc);
    Set(bt, q_bt, p_bt);
    offset[0] = off;
    drift[0] = dr;
  }
  static void Set(const Pose& T, double* q, double* p) {
    q[0] = T.q.x(), q[1] = T.q.y(), q[2] = T.q.z(), q[3] = T.q.w();
    for (int k = 0; k < 3; ++k) p[k] = T.p[k];
  }
  std::vector<double*> Blocks() { return {q_tc, p_tc, q_bt, p_bt, offset, drift}; }
};

const Pose kToolCam = Pose::FromRotVec(Eigen::Vector3d(0.1, -0.2, 1.5), Eigen::Vector3d(0.03, -0.05, 0.10));
const Pose kBaseTarget = Pose::FromRotVec(Eigen::Vector3d(3.0, 0.1, 0.2), Eigen::Vector3d(0.8, 0.1, -0.3));

TEST(PoseOnlyResidual, KnownValueOfAPerturbedMeasurementIsThePerturbationOverSigma) {
  const Pose T0 = Pose::FromRotVec(Eigen::Vector3d(0.3, 0.2, -0.1), Eigen::Vector3d(0.5, 0.0, 0.7));
  const PoseSpline sp = ConstantSpline(T0, 12);
  const Pose pred = (T0 * kToolCam).Inverse() * kBaseTarget;
  const Eigen::Vector3d a(0.01, -0.02, 0.005), b(0.003, 0.001, -0.004);
  // r_rot = Log(R_pred R_meas^T) = a for R_meas = Exp(a)^-1 R_pred; r_pos = p_pred - p_meas = b.
  const Pose meas(ExpQ(Eigen::Vector3d(-a)) * pred.q, pred.p - b);
  Vec6 sigma;
  sigma << 1e-3, 2e-3, 3e-3, 1e-3, 2e-3, 4e-3;
  const PoseOnlyResidual f(&sp, meas, 0.35, sigma, RobustLoss{});
  Params x(kToolCam, kBaseTarget, 0.12, 0.01);
  Vec6 r;
  ASSERT_TRUE(f(x.q_tc, x.p_tc, x.q_bt, x.p_bt, x.offset, x.drift, r.data()));
  Vec6 expect;
  expect << a, b;
  expect = expect.cwiseQuotient(sigma);
  EXPECT_LT((r - expect).norm(), 1e-9) << r.transpose() << " vs " << expect.transpose();
  // The measurement itself: zero.
  const PoseOnlyResidual f0(&sp, pred, 0.35, sigma, RobustLoss{});
  ASSERT_TRUE(f0(x.q_tc, x.p_tc, x.q_bt, x.p_bt, x.offset, x.drift, r.data()));
  EXPECT_LT(r.norm(), 1e-12);
}

TEST(PoseOnlyResidual, OffsetDerivativeOnALinearTrajectoryIsMinusTheVelocity) {
  // R = I, T_tool_cam = I: p_pred = p_base_target - v t, so d r_pos / d offset = -v / sigma and
  // d r_pos / d drift = -v t_pc / sigma.
  const Eigen::Vector3d v(0.2, -0.1, 0.05);
  const PoseSpline sp = LinearSpline(v, 20);
  const double t_pc = 0.43, off = 0.31;
  const Pose bt(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  const Pose meas(Eigen::Quaterniond::Identity(), bt.p - v * (t_pc + off));
  Vec6 sigma = Vec6::Constant(0.01);
  ceres::CostFunction* cf = PoseOnlyResidual::Create(&sp, meas, t_pc, sigma, RobustLoss{});
  Params x(Pose(), bt, off, 0.0);
  std::vector<double*> blocks = x.Blocks();
  Vec6 r;
  double jo[6], jd[6];
  double* jac[6] = {nullptr, nullptr, nullptr, nullptr, jo, jd};
  ASSERT_TRUE(cf->Evaluate(blocks.data(), r.data(), jac));
  EXPECT_LT(r.norm(), 1e-12);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(jo[k], 0.0, 1e-9);
    EXPECT_NEAR(jo[3 + k], -v[k] / 0.01, 1e-9);
    EXPECT_NEAR(jd[3 + k], -v[k] * t_pc / 0.01, 1e-9);
  }
  delete cf;
}

TEST(PoseOnlyResidual, JacobianMatchesGradientCheckerWithManifolds) {
  const PoseSpline sp = RandomSpline(3, 20);
  Vec6 sigma;
  sigma << 1e-2, 1e-2, 2e-2, 2e-2, 3e-2, 5e-2;
  LeftQuaternionManifold qm;
  for (const double t_pc : {0.13, 0.695, 0.97}) {  // robot time 0.43, 0.995 (a knot boundary at 1.0), 1.27
    // A measurement near the prediction (rotation errors far from pi, where Log is not smooth).
    const Pose pred = (sp.PoseAt(t_pc + 0.3 + 1e-3 * t_pc) * kToolCam).Inverse() * kBaseTarget;
    const Pose meas(ExpQ(Eigen::Vector3d(0.05, -0.03, 0.02)) * pred.q, pred.p + Eigen::Vector3d(0.01, 0.02, -0.03));
    for (const RobustLoss loss : {RobustLoss{}, RobustLoss{LossType::kHuber, 3.0}}) {
      std::unique_ptr<ceres::CostFunction> cf(PoseOnlyResidual::Create(&sp, meas, t_pc, sigma, loss));
      std::vector<const ceres::Manifold*> manifolds = {&qm, nullptr, &qm, nullptr, nullptr, nullptr};
      ceres::NumericDiffOptions nd;
      nd.relative_step_size = 1e-7;
      ceres::GradientChecker checker(cf.get(), &manifolds, nd);
      Params x(kToolCam, kBaseTarget, 0.3, 1e-3);
      ceres::GradientChecker::ProbeResults res;
      std::vector<double*> blocks = x.Blocks();
      checker.Probe(blocks.data(), 2e-5, &res);
      // The pose blocks (tangent space) against ceres' numeric Jacobian. The time blocks (4: offset, 5: drift) are
      // checked by our own central differences below: ceres' numeric column for the offset disagreed with both
      // autodiff and our differences at some probes (not understood; our differences agree to 1e-5 everywhere).
      for (int blk = 0; blk < 4; ++blk) {
        const Eigen::MatrixXd& ja = res.local_jacobians[blk];
        const Eigen::MatrixXd& jn = res.local_numeric_jacobians[blk];
        EXPECT_LT((ja - jn).cwiseAbs().maxCoeff(), 2e-5 * (1 + jn.cwiseAbs().maxCoeff()))
            << "t_pc " << t_pc << " block " << blk << "\n" << ja << "\n" << jn;
      }
      // The time blocks by central differences of our own (absolute steps).
      Vec6 r0, rp, rm;
      double jo[6], jd[6];
      double* jac[6] = {nullptr, nullptr, nullptr, nullptr, jo, jd};
      ASSERT_TRUE(cf->Evaluate(blocks.data(), r0.data(), jac));
      for (int blk : {4, 5}) {
        const double h = 1e-6, x0 = blocks[blk][0];
        blocks[blk][0] = x0 + h;
        cf->Evaluate(blocks.data(), rp.data(), nullptr);
        blocks[blk][0] = x0 - h;
        cf->Evaluate(blocks.data(), rm.data(), nullptr);
        blocks[blk][0] = x0;
        const Vec6 fd = (rp - rm) / (2 * h);
        for (int k = 0; k < 6; ++k)
          EXPECT_NEAR((blk == 4 ? jo : jd)[k], fd[k], 1e-5 * (1 + std::abs(fd[k]))) << "block " << blk << " row " << k;
      }
    }
  }
}

TEST(PoseOnlyResidual, OffsetDerivativeIsContinuousAcrossASegmentBoundary) {
  // Robot time t_pc + offset crosses the knot boundary at 1.0 s between the two evaluations of the central
  // difference; the spline is C2 there, so autodiff and central differences agree.
  const PoseSpline sp = RandomSpline(5, 20);
  const Pose meas = Pose::FromRotVec(Eigen::Vector3d(0.4, -1.0, 2.0), Eigen::Vector3d(0.1, 0.2, 0.9));
  const Vec6 sigma = Vec6::Constant(1e-3);
  std::unique_ptr<ceres::CostFunction> cf(PoseOnlyResidual::Create(&sp, meas, 0.7, sigma, RobustLoss{}));
  Params x(kToolCam, kBaseTarget, 0.3, 0.0);  // t_robot = 1.0 exactly
  std::vector<double*> blocks = x.Blocks();
  Vec6 r, rp, rm;
  double jo[6];
  double* jac[6] = {nullptr, nullptr, nullptr, nullptr, jo, nullptr};
  ASSERT_TRUE(cf->Evaluate(blocks.data(), r.data(), jac));
  const double h = 1e-6;
  x.offset[0] = 0.3 + h;
  ASSERT_TRUE(cf->Evaluate(blocks.data(), rp.data(), nullptr));
  x.offset[0] = 0.3 - h;
  ASSERT_TRUE(cf->Evaluate(blocks.data(), rm.data(), nullptr));
  const Vec6 fd = (rp - rm) / (2 * h);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(jo[k], fd[k], 1e-5 * (1 + std::abs(fd[k]))) << k;
  EXPECT_GT(fd.norm(), 1.0);  // the derivative is not trivially zero
}

TEST(PoseOnlyResidual, SplinePoseAtEqualsPoseSplineInDoubles) {
  const PoseSpline sp = RandomSpline(7, 15);
  for (const double t : {0.0, 0.37, 0.5, 1.199}) {
    Quat<double> q;
    Vec3<double> p;
    SplinePoseAt(sp, t, &q, &p);
    const Pose ref = sp.PoseAt(t);
    EXPECT_LT((p - ref.p).norm(), 1e-12);
    EXPECT_LT(LogQ(Eigen::Quaterniond(q * ref.q.conjugate())).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace rigcal
