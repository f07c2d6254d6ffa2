// The IMU measurement model (models/imu_model.h): known values, and the accelerometer model against a central
// finite difference of the IMU origin's position in base, which settles the sign of the tangential term.
#include "rigcal/models/imu_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "rigcal/core/lie.h"
#include "rigcal/sim/trajectory.h"

namespace rigcal {
namespace {

TEST(ImuModel, AccelAndGyroMatricesHaveTheDocumentedLayout) {
  const double a[6] = {1.1, 0.2, 1.3, 0.4, 0.5, 1.6};
  Eigen::Matrix3d Ma_expected;
  Ma_expected << 1.1, 0, 0, 0.2, 1.3, 0, 0.4, 0.5, 1.6;
  EXPECT_EQ(AccelMatrix(a), Ma_expected);
  const double g[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  Eigen::Matrix3d Mg_expected;
  Mg_expected << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  EXPECT_EQ(GyroMatrix(g), Mg_expected);
}

// Hand-computed case. Tool at the base origin, unrotated; a_tool = (0.1, 0, 0), w = (0, 0, 1), alpha = (0, 0, 2);
// camera = tool; IMU at p_cam_imu = (0.5, 0, 0), rotated Rz(90 deg) against the camera.
//   r = (0.5, 0, 0); alpha x r = (0, 1, 0); w x (w x r) = (-0.5, 0, 0)  ->  a_imu = (-0.4, 1, 0)
//   a_imu - g = (-0.4, 1, 9.81);  R_base_imu^T = Rz(90)^T: (x, y, z) -> (y, -x, z)  ->  (1, 0.4, 9.81)
//   M_a = [2 0 0; 0.1 1 0; 0 0 1]  ->  (2, 0.5, 9.81);  + b_a (0.01, 0.02, 0.03)  ->  (2.01, 0.52, 9.84)
//   w_imu = Rz(90)^T (0, 0, 1) = (0, 0, 1); M_g = [1 0 0.5; 0 1 0; 0 0 2] -> (0.5, 0, 2); + b_g -> (0.501, 0, 2)
TEST(ImuModel, PredictImuMatchesAHandComputedCase) {
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Rz90 = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double ma[6] = {2, 0.1, 1, 0, 0, 1};
  const double mg[9] = {1, 0, 0.5, 0, 1, 0, 0, 0, 2};
  Eigen::Vector3d gyro, accel;
  PredictImu<double>(I, Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 2), I,
                     Eigen::Vector3d::Zero(), Rz90, Eigen::Vector3d(0.5, 0, 0), GyroMatrix(mg),
                     Eigen::Vector3d(0.001, 0, 0), AccelMatrix(ma), Eigen::Vector3d(0.01, 0.02, 0.03),
                     Eigen::Vector3d(0, 0, -9.81), &gyro, &accel);
  EXPECT_LT((accel - Eigen::Vector3d(2.01, 0.52, 9.84)).norm(), 1e-12) << accel.transpose();
  EXPECT_LT((gyro - Eigen::Vector3d(0.501, 0, 2)).norm(), 1e-12) << gyro.transpose();
}

TEST(ImuModel, GravityFromTiltIsLevelWithoutTiltAndKeepsTheMagnitude) {
  const double level[2] = {0.0, 0.0};
  EXPECT_LT((GravityFromTilt(level, 9.81) - Eigen::Vector3d(0, 0, -9.81)).norm(), 1e-15);
  const double tilt[2] = {0.01, -0.02};
  const Eigen::Vector3d g = GravityFromTilt(tilt, 9.81);
  EXPECT_NEAR(g.norm(), 9.81, 1e-12);
  EXPECT_NEAR(std::acos(-g.z() / 9.81), std::hypot(0.01, 0.02), 1e-9);
}

// A motion with strong angular acceleration: the seed's roll excitation and the 6-dof experiment.
SimTrajectory Motion() {
  TrajectoryOptions o;
  o.axis_duration = 8.0;
  o.experiment_duration = 20.0;
  o.experiment_rotation_amplitude = 0.5;
  return SimTrajectory(
      o, Pose(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())), Eigen::Vector3d(0.6, 0.1, 0.7)));
}

// d2/dt2 of p_base_tool(t) + R_base_tool(t) r from poses alone (no analytic derivatives): central second
// difference, Richardson-extrapolated from steps 2h and h (error O(h^4) + rounding ~ 1e-16 / h^2).
Eigen::Vector3d PointAccelerationFd(const SimTrajectory& traj, double t, const Eigen::Vector3d& r, double h) {
  auto pos = [&](double s) {
    const Pose T = traj.Evaluate(s).T_base_tool;
    return Eigen::Vector3d(T * r);
  };
  auto d2 = [&](double k) { return Eigen::Vector3d((pos(t + k) - 2.0 * pos(t) + pos(t - k)) / (k * k)); };
  return (4.0 * d2(h) - d2(2 * h)) / 3.0;
}

TEST(ImuModel, TangentialTermIsPlusAlphaCrossRAndTheSeedsMinusSignIsWrong) {
  const SimTrajectory traj = Motion();
  const Eigen::Vector3d r(0.003, -0.002, 0.12);  // the seed's lever arm: 12 cm along z
  const double h = 1e-3;
  double max_err_plus = 0.0, max_err_minus = 0.0, max_tangential = 0.0;
  for (const ProtocolSegment& seg : traj.protocol()) {
    if (seg.kind == "still") continue;
    for (int k = 1; k < 40; ++k) {
      const double t = seg.start + k * seg.duration / 40.0;
      const ToolState s = traj.Evaluate(t);
      const Eigen::Matrix3d R = s.T_base_tool.R();
      const Eigen::Vector3d fd = PointAccelerationFd(traj, t, r, h);
      const Eigen::Vector3d plus = PointAcceleration(R, s.a_base, s.w_tool, s.alpha_tool, r);
      // Seed eq. (3.1): A_imu = A_cam + W x (W x P) - W_dot x P.
      const Eigen::Vector3d minus = s.a_base + R * (s.w_tool.cross(s.w_tool.cross(r)) - s.alpha_tool.cross(r));
      max_err_plus = std::max(max_err_plus, (plus - fd).norm());
      max_err_minus = std::max(max_err_minus, (minus - fd).norm());
      max_tangential = std::max(max_tangential, s.alpha_tool.cross(r).norm());
    }
  }
  std::printf(
      "accelerometer model vs finite difference: max error %.3g m/s^2 with +alpha x r, %.3g m/s^2 with "
      "-alpha x r (max |alpha x r| = %.3g m/s^2)\n",
      max_err_plus, max_err_minus, max_tangential);
  EXPECT_LT(max_err_plus, 1e-6);
  EXPECT_GT(max_tangential, 0.02);
  // The minus sign is off by 2 |alpha x r|: orders of magnitude beyond the finite difference's error.
  EXPECT_GT(max_err_minus, 1.9 * max_tangential);
  EXPECT_GT(max_err_minus, 1000.0 * max_err_plus);
}

// The whole accelerometer chain (extrinsics, gravity, frames) against finite differences: with M = I and no bias,
// a_meas = R_base_imu^T (d2/dt2 p_base_imu - g_base) and w_meas = body rate of R_base_imu.
TEST(ImuModel, PredictImuMatchesFiniteDifferencesOfTheImuPose) {
  const SimTrajectory traj = Motion();
  const Pose T_tool_cam = Pose::FromRotVec(Eigen::Vector3d(0.02, -0.03, 0.04), Eigen::Vector3d(0.02, -0.03, 0.05));
  const Pose T_cam_imu = Pose::FromRotVec(Eigen::Vector3d(0.017, -0.011, 0.026), Eigen::Vector3d(0.003, -0.002, 0.12));
  const Pose T_tool_imu = T_tool_cam * T_cam_imu;
  const Eigen::Vector3d g(0.02, -0.01, -9.81);
  const double h = 1e-3;
  const double ident_a[6] = {1, 0, 1, 0, 0, 1};
  const double ident_g[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (double t = 0.3; t < traj.duration(); t += 1.7) {
    const ToolState s = traj.Evaluate(t);
    Eigen::Vector3d gyro, accel;
    PredictImu<double>(s.T_base_tool.R(), s.a_base, s.w_tool, s.alpha_tool, T_tool_cam.R(), T_tool_cam.p, T_cam_imu.R(),
                       T_cam_imu.p, GyroMatrix(ident_g), Eigen::Vector3d::Zero(), AccelMatrix(ident_a),
                       Eigen::Vector3d::Zero(), g, &gyro, &accel);
    auto imu_pose = [&](double u) { return traj.Evaluate(u).T_base_tool * T_tool_imu; };
    const Pose T0 = imu_pose(t);
    const Eigen::Vector3d accel_fd = T0.R().transpose() * (PointAccelerationFd(traj, t, T_tool_imu.p, h) - g);
    const double hg = 1e-4;  // first derivative: truncation ~ hg^2, rounding ~ 1e-16 / hg
    const Eigen::Vector3d gyro_fd =
        LogQ(Eigen::Quaterniond(imu_pose(t - hg).q.conjugate() * imu_pose(t + hg).q)) / (2 * hg);
    EXPECT_LT((accel - accel_fd).norm(), 1e-6) << "t = " << t;
    EXPECT_LT((gyro - gyro_fd).norm(), 1e-7) << "t = " << t;
  }
}

}  // namespace
}  // namespace rigcal
