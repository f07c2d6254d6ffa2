// Robot pose residual (DESIGN.md).
//
// Prediction: the spline's T_base_tool at the pose's robot time t_r (segment
// and u fixed at construction: robot stamps need no clock parameter).
// Error:      r = [ Log(R_meas^T R(t_r)) ; p(t_r) - p_meas ]   (rad, m)
// Whitening:  r_rot / sigma_rot, r_pos / sigma_pos, then the robust loss (losses.robot) per triad
//             (rotation, position), as the IMU's per gyro and accelerometer triad (residuals/robust.h).
// Parameter blocks: q0..q3 (4 each, knot quaternions x y z w), p0..p3 (3 each).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include "rigcal/core/pose.h"
#include "rigcal/models/spline.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

class RobotPoseResidual {
 public:
  RobotPoseResidual(const Pose& measured, double u, double inv_dt, double sigma_rot, double sigma_pos,
                    RobustLoss loss = {})
      : q_meas_inv_(measured.q.conjugate()),
        p_meas_(measured.p),
        u_(u),
        inv_dt_(inv_dt),
        w_rot_(1.0 / sigma_rot),
        w_pos_(1.0 / sigma_pos),
        loss_(loss) {}

  template <typename T>
  bool operator()(const T* q0, const T* q1, const T* q2, const T* q3, const T* p0, const T* p1, const T* p2,
                  const T* p3, T* residual) const {
    const T* qs[4] = {q0, q1, q2, q3};
    const T* ps[4] = {p0, p1, p2, p3};
    SplineSample<T> s;
    EvaluateSplineSegment(qs, ps, T(u_), inv_dt_, 0, &s);
    const T q[4] = {s.q.x(), s.q.y(), s.q.z(), s.q.w()};
    return FromState(q, s.p.data(), residual);
  }

  // The residual from the spline's pose at u: q (x, y, z, w) and p (the split RobotPoseCost's second stage).
  template <typename T>
  bool FromState(const T* q, const T* p, T* residual) const {
    const Vec3<T> dr = LogQ(Quat<T>(q_meas_inv_.cast<T>() * QuatFromArray(q)));
    for (int i = 0; i < 3; ++i) {
      residual[i] = dr[i] * T(w_rot_);
      residual[3 + i] = (p[i] - T(p_meas_[i])) * T(w_pos_);
    }
    loss_.Apply(residual, 3);
    loss_.Apply(residual + 3, 3);
    return true;
  }

  double u() const { return u_; }
  // The measurement and weights, for RobotPoseCost's closed-form second stage.
  const Eigen::Quaterniond& q_meas_inv() const { return q_meas_inv_; }
  const Eigen::Vector3d& p_meas() const { return p_meas_; }
  double w_rot() const { return w_rot_; }
  double w_pos() const { return w_pos_; }
  // The whitening set again (JointProblem::Renoise).
  void SetSigmas(double sigma_rot, double sigma_pos) {
    w_rot_ = 1.0 / sigma_rot;
    w_pos_ = 1.0 / sigma_pos;
  }
  const RobustLoss& loss() const { return loss_; }

  static ceres::CostFunction* Create(const Pose& measured, double u, double inv_dt, double sigma_rot,
                                     double sigma_pos, RobustLoss loss = {}) {
    return new ceres::AutoDiffCostFunction<RobotPoseResidual, 6, 4, 4, 4, 4, 3, 3, 3, 3>(
        new RobotPoseResidual(measured, u, inv_dt, sigma_rot, sigma_pos, loss));
  }

 private:
  Eigen::Quaterniond q_meas_inv_;
  Eigen::Vector3d p_meas_;
  double u_, inv_dt_, w_rot_, w_pos_;
  RobustLoss loss_;
};

}  // namespace rigcal
