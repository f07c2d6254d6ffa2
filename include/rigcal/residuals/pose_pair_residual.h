// The pose-only problem's residual (solver/pose_only.h): a camera-from-target pose measured by the camera's own
// target tracker (PC clock) against the prediction from the robot's trajectory (robot clock).
//
// Clock (DESIGN.md): t_robot = t_pc + offset + drift * t_pc   (t_pc in s from the solver's PC reference).
// Prediction: T_base_tool(t_robot) from the fixed robot spline (models/spline.h PoseSpline, SplinePoseAt below),
//   T_cam_target_pred = (T_base_tool(t_robot) T_tool_cam)^-1 T_base_target   (camera_from_target.h).
// Error (6-vector, camera frame), whitened per component by sigma_k:
//   r_rot = Log(R_pred R_meas^T)   [rad]   (R_meas = Exp(r_rot)^-1 R_pred: left perturbation, camera frame)
//   r_pos = p_pred - p_meas        [m]
//   r_k / sigma_k, then the robust loss (robust.h) on the whitened 6-vector.
// Parameter blocks: q_tool_cam (4, x y z w), p_tool_cam (3), q_base_target (4), p_base_target (3), offset (1, s,
// relative to the solver's time references), drift (1).
// Eye-to-hand (the camera fixed in the base, the target on the tool): the same chain with the robot pose inverted,
//   T_cam_target_pred = (T_base_tool(t)^-1 T_base_cam)^-1 T_tool_target = T_base_cam^-1 T_base_tool(t) T_tool_target,
// the two pose blocks then holding T_base_cam and T_tool_target.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/models/spline.h"
#include "rigcal/residuals/camera_from_target.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

// Interpolated T_base_tool at robot time t (s, the spline's time) for any scalar: the segment is chosen from
// the scalar part of t (clamped to the spline's range; outside it the end segment's polynomial is extended).
template <typename T>
void SplinePoseAt(const PoseSpline& sp, const T& t, Quat<T>* q, Vec3<T>* p);

// The residual above for one camera pose.
struct PoseOnlyResidual {
  PoseOnlyResidual(const PoseSpline* spline,
                   const Pose& T_cam_target_meas,
                   double t_pc,
                   const Eigen::Matrix<double, 6, 1>& sigma,
                   RobustLoss loss,
                   bool eye_to_hand = false)
      : spline_(spline),
        meas_(T_cam_target_meas),
        t_pc_(t_pc),
        inv_sigma_(sigma.cwiseInverse()),
        loss_(loss),
        eye_to_hand_(eye_to_hand) {}

  template <typename T>
  bool operator()(
      const T* q_tc, const T* p_tc, const T* q_bt, const T* p_bt, const T* offset, const T* drift, T* r) const;

  static ceres::CostFunction* Create(const PoseSpline* spline,
                                     const Pose& T_cam_target_meas,
                                     double t_pc,
                                     const Eigen::Matrix<double, 6, 1>& sigma,
                                     RobustLoss loss,
                                     bool eye_to_hand = false) {
    return new ceres::AutoDiffCostFunction<PoseOnlyResidual, 6, 4, 3, 4, 3, 1, 1>(
        new PoseOnlyResidual(spline, T_cam_target_meas, t_pc, sigma, loss, eye_to_hand));
  }

  const PoseSpline* spline_;
  Pose meas_;
  double t_pc_;
  Eigen::Matrix<double, 6, 1> inv_sigma_;
  RobustLoss loss_;
  bool eye_to_hand_ = false;
};

// ---- implementation of the templates ----

namespace pose_only_internal {
inline double Scalar(double x) { return x; }
template <typename T, int N>
double Scalar(const ceres::Jet<T, N>& x) {
  return x.a;
}
}  // namespace pose_only_internal

template <typename T>
void SplinePoseAt(const PoseSpline& sp, const T& t, Quat<T>* q, Vec3<T>* p) {
  const T s = (t - T(sp.t0)) / T(sp.dt);
  int i = static_cast<int>(std::floor(pose_only_internal::Scalar(s)));
  i = std::max(0, std::min(i, sp.num_segments() - 1));
  const T u = s - T(static_cast<double>(i));
  T qk[4][4], pk[4][3];
  const T* qs[4];
  const T* ps[4];
  for (int k = 0; k < 4; ++k) {
    for (int m = 0; m < 4; ++m) qk[k][m] = T(sp.q[i + k][m]);
    for (int m = 0; m < 3; ++m) pk[k][m] = T(sp.p[i + k][m]);
    qs[k] = qk[k];
    ps[k] = pk[k];
  }
  SplineSample<T> smp;
  EvaluateSplineSegment(qs, ps, u, 1.0 / sp.dt, 0, &smp);
  *q = smp.q;
  *p = smp.p;
}

template <typename T>
bool PoseOnlyResidual::operator()(
    const T* q_tc, const T* p_tc, const T* q_bt, const T* p_bt, const T* offset, const T* drift, T* r) const {
  const T t_robot = T(t_pc_) + offset[0] + drift[0] * T(t_pc_);
  Quat<T> q_b_tool;
  Vec3<T> p_b_tool;
  SplinePoseAt(*spline_, t_robot, &q_b_tool, &p_b_tool);
  if (eye_to_hand_) {  // T_tool_base
    q_b_tool = q_b_tool.conjugate();
    p_b_tool = -(q_b_tool * p_b_tool);
  }
  Quat<T> q_pred;
  Vec3<T> p_pred;
  CameraFromTarget<T>(q_b_tool, p_b_tool, QuatFromArray(q_tc), Vec3<T>(p_tc[0], p_tc[1], p_tc[2]), QuatFromArray(q_bt),
                      Vec3<T>(p_bt[0], p_bt[1], p_bt[2]), &q_pred, &p_pred);
  const Quat<T> q_meas_inv = meas_.q.conjugate().cast<T>();
  const Vec3<T> e_rot = LogQ(Quat<T>(q_pred * q_meas_inv));
  const Vec3<T> e_pos = p_pred - meas_.p.cast<T>();
  for (int k = 0; k < 3; ++k) {
    r[k] = e_rot[k] * T(inv_sigma_[k]);
    r[3 + k] = e_pos[k] * T(inv_sigma_[3 + k]);
  }
  loss_.Apply(r, 6);
  return true;
}

}  // namespace rigcal
