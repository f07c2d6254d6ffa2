// Gyro + accelerometer residual of one IMU sample (DESIGN.md), one block per sample.
//
// Time:       t = t_i + clock.offset (+ drift), see clock.h; segment fixed at construction.
// State:      R_base_tool, a_base_tool, w_tool, alpha_tool from the spline (derivatives 2).
// Prediction: PredictImu() of models/imu_model.h:
//   w_meas = M_g R_tool_imu^T w_tool + b_g
//   a_meas = M_a R_base_imu^T (a_base_tool + R_base_tool (alpha x r + w x (w x r)) - g_base) + b_a
//   r = R_tool_cam p_cam_imu + p_tool_cam;  g_base = Exp([tilt_x, tilt_y, 0]) (0, 0, -g)
// Error:      [(w_pred - w_meas) / sigma_g ; (a_pred - a_meas) / sigma_a], robust loss per triad.
// Parameter blocks: q0..q3 (4), p0..p3 (3), q_tool_cam (4), p_tool_cam (3), q_cam_imu (4),
//   p_cam_imu (3), gyro_M (9, row-major), gyro_bias (3), accel_M (6: M00 M10 M11 M20 M21 M22),
//   accel_bias (3), gravity_tilt (2, rad), clock (3).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include "rigcal/models/imu_model.h"
#include "rigcal/models/spline.h"
#include "rigcal/residuals/clock.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

class ImuResidual {
 public:
  ImuResidual(const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel, double t_pc, double t_segment, double inv_dt,
              double sigma_gyro, double sigma_accel, double gravity, RobustLoss gyro_loss, RobustLoss accel_loss)
      : gyro_(gyro),
        accel_(accel),
        t_pc_(t_pc),
        t_segment_(t_segment),
        inv_dt_(inv_dt),
        w_gyro_(1.0 / sigma_gyro),
        w_accel_(1.0 / sigma_accel),
        gravity_(gravity),
        gyro_loss_(gyro_loss),
        accel_loss_(accel_loss) {}

  template <typename T>
  bool operator()(const T* q0, const T* q1, const T* q2, const T* q3, const T* p0, const T* p1, const T* p2,
                  const T* p3, const T* q_tool_cam, const T* p_tool_cam, const T* q_cam_imu, const T* p_cam_imu,
                  const T* gyro_M, const T* gyro_bias, const T* accel_M, const T* accel_bias, const T* gravity_tilt,
                  const T* clock, T* residual) const {
    const T t = RobotTime(clock, t_pc_, false);
    const T u = (t - T(t_segment_)) * T(inv_dt_);
    const T* qs[4] = {q0, q1, q2, q3};
    const T* ps[4] = {p0, p1, p2, p3};
    SplineSample<T> s;
    EvaluateSplineSegment(qs, ps, u, inv_dt_, 2, &s);
    const T state[16] = {s.q.x(), s.q.y(), s.q.z(), s.q.w(), s.p.x(), s.p.y(), s.p.z(), s.a.x(),
                         s.a.y(), s.a.z(), s.w.x(), s.w.y(), s.w.z(), s.alpha.x(), s.alpha.y(), s.alpha.z()};
    return FromState(state, q_tool_cam, p_tool_cam, q_cam_imu, p_cam_imu, gyro_M, gyro_bias, accel_M, accel_bias,
                     gravity_tilt, residual);
  }

  // The prediction from the spline state [q (x y z w), p, a, w, alpha] (16) and the calibration.
  template <typename T>
  bool FromState(const T* state, const T* q_tool_cam, const T* p_tool_cam, const T* q_cam_imu, const T* p_cam_imu,
                 const T* gyro_M, const T* gyro_bias, const T* accel_M, const T* accel_bias, const T* gravity_tilt,
                 T* residual) const {
    T kin[6];
    Kinematics(state, q_tool_cam, p_tool_cam, q_cam_imu, p_cam_imu, gravity_tilt, kin);
    return Sensor(kin, gyro_M, gyro_bias, accel_M, accel_bias, residual);
  }

  // The IMU's true angular rate and specific force in its axes, kin = [w_imu, f_imu] (6), from the spline state,
  // the extrinsics and gravity (the split ImuCost's first calibration stage).
  template <typename T>
  void Kinematics(const T* state, const T* q_tool_cam, const T* p_tool_cam, const T* q_cam_imu, const T* p_cam_imu,
                  const T* gravity_tilt, T* kin) const {
    const Quat<T> q(state[3], state[0], state[1], state[2]);
    const Vec3<T> a(state[7], state[8], state[9]), w(state[10], state[11], state[12]),
        alpha(state[13], state[14], state[15]);
    Vec3<T> w_imu, f_imu;
    ImuKinematics<T>(q.toRotationMatrix(), a, w, alpha, QuatFromArray(q_tool_cam).toRotationMatrix(),
                     Eigen::Map<const Vec3<T>>(p_tool_cam), QuatFromArray(q_cam_imu).toRotationMatrix(),
                     Eigen::Map<const Vec3<T>>(p_cam_imu), GravityFromTilt(gravity_tilt, gravity_), &w_imu, &f_imu);
    for (int i = 0; i < 3; ++i) {
      kin[i] = w_imu[i];
      kin[3 + i] = f_imu[i];
    }
  }

  // The whitened (robust) residuals from kin = [w_imu, f_imu] and the sensor model (PredictImu's M and b).
  template <typename T>
  bool Sensor(const T* kin, const T* gyro_M, const T* gyro_bias, const T* accel_M, const T* accel_bias,
              T* residual) const {
    const Vec3<T> w_imu(kin[0], kin[1], kin[2]), f_imu(kin[3], kin[4], kin[5]);
    const Vec3<T> w_pred = GyroMatrix(gyro_M) * w_imu + Eigen::Map<const Vec3<T>>(gyro_bias);
    const Vec3<T> a_pred = AccelMatrix(accel_M) * f_imu + Eigen::Map<const Vec3<T>>(accel_bias);
    for (int i = 0; i < 3; ++i) {
      residual[i] = (w_pred[i] - T(gyro_[i])) * T(w_gyro_);
      residual[3 + i] = (a_pred[i] - T(accel_[i])) * T(w_accel_);
    }
    gyro_loss_.Apply(residual, 3);
    accel_loss_.Apply(residual + 3, 3);
    return true;
  }

  // Robot time of the sample and its derivative with respect to the clock block.
  double Time(const double* clock, double* dt_dclock) const {
    dt_dclock[0] = 1.0;
    dt_dclock[1] = t_pc_;
    dt_dclock[2] = 0.0;
    return RobotTime(clock, t_pc_, false);
  }
  double t_segment() const { return t_segment_; }
  double inv_dt() const { return inv_dt_; }
  // The measurement and model constants, for ImuCost's closed-form Jacobians.
  const Eigen::Vector3d& gyro() const { return gyro_; }
  const Eigen::Vector3d& accel() const { return accel_; }
  double w_gyro() const { return w_gyro_; }
  double w_accel() const { return w_accel_; }
  // The whitening set again (JointProblem::Renoise).
  void SetSigmas(double sigma_gyro, double sigma_accel) {
    w_gyro_ = 1.0 / sigma_gyro;
    w_accel_ = 1.0 / sigma_accel;
  }
  double gravity() const { return gravity_; }
  const RobustLoss& gyro_loss() const { return gyro_loss_; }
  const RobustLoss& accel_loss() const { return accel_loss_; }

  static ceres::CostFunction* Create(ImuResidual* functor) {
    return new ceres::AutoDiffCostFunction<ImuResidual, 6, 4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3, 9, 3, 6, 3, 2, 3>(
        functor);
  }

 private:
  Eigen::Vector3d gyro_, accel_;
  double t_pc_, t_segment_, inv_dt_, w_gyro_, w_accel_, gravity_;
  RobustLoss gyro_loss_, accel_loss_;
};

}  // namespace rigcal
