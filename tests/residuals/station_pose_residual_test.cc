// StationPoseResidual (residuals/station_pose_residual.h): known values and the Jacobian against central
// differences in the tangent spaces (the full-angle left quaternion manifold on the rotation blocks).
#include "rigcal/residuals/station_pose_residual.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "rigcal/residuals/manifolds.h"

namespace rigcal {
namespace {

Pose RandomPose(std::mt19937* rng, double t_scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Pose::FromRotVec(Eigen::Vector3d(n(*rng), n(*rng), n(*rng)),
                          t_scale * Eigen::Vector3d(n(*rng), n(*rng), n(*rng)));
}

struct Values {
  double qx[4], px[3], qz[4], pz[3];
  void Set(const Pose& X, const Pose& Z) {
    for (int k = 0; k < 4; ++k) qx[k] = X.q.coeffs()[k], qz[k] = Z.q.coeffs()[k];
    for (int k = 0; k < 3; ++k) px[k] = X.p[k], pz[k] = Z.p[k];
  }
};

Eigen::Matrix<double, 6, 1> Evaluate(const StationPoseResidual& f, const Values& v) {
  Eigen::Matrix<double, 6, 1> r;
  f(v.qx, v.px, v.qz, v.pz, r.data());
  return r;
}

TEST(StationPoseResidual, ZeroOnAClosedLoopForBothRigs) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose X = RandomPose(&rng, 0.3), Z = RandomPose(&rng, 1.0), C = RandomPose(&rng, 0.5);
    const Pose B = (C * X).Inverse() * Z;  // C X B = Z
    Values v;
    v.Set(X, Z);
    const StationPoseResidual f(C, B, Eigen::Matrix<double, 6, 1>::Constant(1e-3), RobustLoss{});
    EXPECT_LT(Evaluate(f, v).norm(), 1e-9);
  }
}

TEST(StationPoseResidual, KnownPerturbationGivesItsWhitenedValue) {
  // The measured camera pose turned by phi about the camera axes and moved by dp: the residual is
  // (-phi / sigma_rot, -dp / sigma_pos) to first order (R_pred R_meas^T = Exp(-phi) exactly for R_meas = Exp(phi)
  // R_pred).
  std::mt19937 rng(5);
  const Pose X = RandomPose(&rng, 0.3), Z = RandomPose(&rng, 1.0), C = RandomPose(&rng, 0.5);
  const Pose B = (C * X).Inverse() * Z;
  const Eigen::Vector3d phi(0.002, -0.001, 0.003), dp(0.004, 0.0, -0.002);
  const Pose B_meas(ExpQ<double>(phi) * B.q, B.p + dp);
  Eigen::Matrix<double, 6, 1> sigma;
  sigma << 1e-3, 2e-3, 1e-3, 1e-3, 1e-3, 4e-3;
  const StationPoseResidual f(C, B_meas, sigma, RobustLoss{});
  Values v;
  v.Set(X, Z);
  const Eigen::Matrix<double, 6, 1> r = Evaluate(f, v);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r[k], -phi[k] / sigma[k], 1e-9);
    EXPECT_NEAR(r[3 + k], -dp[k] / sigma[3 + k], 1e-12);
  }
}

TEST(StationPoseResidual, HuberActsOnTheWholeSixVector) {
  std::mt19937 rng(9);
  const Pose X = RandomPose(&rng, 0.3), Z = RandomPose(&rng, 1.0), C = RandomPose(&rng, 0.5);
  const Pose B = (C * X).Inverse() * Z;
  const Pose B_meas(B.q, B.p + Eigen::Vector3d(0.05, 0, 0));  // 50 sigma along x
  Values v;
  v.Set(X, Z);
  const auto sig = Eigen::Matrix<double, 6, 1>::Constant(1e-3);
  const Eigen::Matrix<double, 6, 1> plain = Evaluate(StationPoseResidual(C, B_meas, sig, RobustLoss{}), v);
  const Eigen::Matrix<double, 6, 1> hub =
      Evaluate(StationPoseResidual(C, B_meas, sig, RobustLoss{LossType::kHuber, 3.0}), v);
  const double s = plain.squaredNorm();
  EXPECT_NEAR(hub.squaredNorm(), 2 * 3.0 * std::sqrt(s) - 9.0, 1e-6 * s);
  EXPECT_NEAR(hub.normalized().dot(plain.normalized()), 1.0, 1e-12);  // rescaled, not turned
}

TEST(StationPoseResidual, JacobianMatchesCentralDifferencesInTheTangentSpace) {
  std::mt19937 rng(11);
  LeftQuaternionManifold quat;
  ceres::EuclideanManifold<3> vec;
  for (int trial = 0; trial < 5; ++trial) {
    const Pose X = RandomPose(&rng, 0.3), Z = RandomPose(&rng, 1.0), C = RandomPose(&rng, 0.5);
    const Pose B = (C * RandomPose(&rng, 0.01) * X).Inverse() * Z;  // not a closed loop: residual away from 0
    Eigen::Matrix<double, 6, 1> sigma;
    sigma << 1e-3, 1e-3, 2e-3, 1e-3, 3e-3, 1e-3;
    std::unique_ptr<ceres::CostFunction> cf(StationPoseResidual::Create(C, B, sigma, RobustLoss{}));
    Values v;
    v.Set(X, Z);
    const std::vector<const ceres::Manifold*> manifolds = {&quat, &vec, &quat, &vec};
    ceres::NumericDiffOptions nd;
    nd.ridders_relative_initial_step_size = 1e-6;
    ceres::GradientChecker checker(cf.get(), &manifolds, nd);
    ceres::GradientChecker::ProbeResults res;
    std::vector<double*> params = {v.qx, v.px, v.qz, v.pz};
    checker.Probe(params.data(), 1e-5, &res);
    ASSERT_TRUE(res.return_value) << res.error_log;
    for (size_t k = 0; k < 4; ++k) {
      const ceres::Matrix& J = res.local_jacobians[k];
      const ceres::Matrix& N = res.local_numeric_jacobians[k];
      const double err = ((J - N).array().abs() / (1.0 + N.array().abs())).maxCoeff();
      EXPECT_LT(err, 1e-5) << "block " << k << "\n" << J << "\n" << N;
    }
  }
}

}  // namespace
}  // namespace rigcal
