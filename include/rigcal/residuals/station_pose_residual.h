// The pose-pair residual of a robot station (solver/pose_pairs.h): the camera's measured pose of the target at
// one station against the one predicted from the robot's pose there, as MoveIt Calibration and easy_handeye users
// record them (AX = XB / AX = ZB pairs, no corners, no clock).
//
// Rig (DESIGN.md names):
//   eye_in_hand: X = T_tool_cam, Z = T_base_target, C_i = T_base_tool_i (the robot's pose);
//   eye_to_hand: X = T_base_cam, Z = T_tool_target, C_i = T_tool_base_i = T_base_tool_i^-1.
// Both rigs close the loop C_i X T_cam_target_i = Z, so one prediction serves:
//   T_cam_target_pred = (C_i X)^-1 Z                 (camera_from_target.h, with C_i in the place of T_base_tool)
// Error (6-vector, camera frame), whitened per component by sigma_k (3 rotation sigmas [rad], 3 position [m]):
//   r_rot = Log(R_pred R_meas^T)   [rad]   (left perturbation in the camera frame)
//   r_pos = p_pred - p_meas        [m]
//   r_k / sigma_k, then the robust loss (robust.h) on the whitened 6-vector.
// Parameter blocks: q_X (4, x y z w), p_X (3, m), q_Z (4), p_Z (3).
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/residuals/camera_from_target.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

struct StationPoseResidual {
  StationPoseResidual(const Pose& C,
                      const Pose& T_cam_target_meas,
                      const Eigen::Matrix<double, 6, 1>& sigma,
                      RobustLoss loss)
      : C_(C), meas_(T_cam_target_meas), inv_sigma_(sigma.cwiseInverse()), loss_(loss) {}

  template <typename T>
  bool operator()(const T* q_x, const T* p_x, const T* q_z, const T* p_z, T* r) const {
    const Quat<T> qc = C_.q.cast<T>();
    const Vec3<T> pc = C_.p.cast<T>();
    Quat<T> q_ct;
    Vec3<T> p_ct;
    CameraFromTarget<T>(qc, pc, QuatFromArray(q_x), Eigen::Map<const Vec3<T>>(p_x), QuatFromArray(q_z),
                        Eigen::Map<const Vec3<T>>(p_z), &q_ct, &p_ct);
    const Vec3<T> r_rot = LogQ<T>(q_ct * meas_.q.cast<T>().conjugate());
    const Vec3<T> r_pos = p_ct - meas_.p.cast<T>();
    for (int k = 0; k < 3; ++k) {
      r[k] = r_rot[k] * T(inv_sigma_[k]);
      r[3 + k] = r_pos[k] * T(inv_sigma_[3 + k]);
    }
    loss_.Apply(r, 6);
    return true;
  }

  static ceres::CostFunction* Create(const Pose& C,
                                     const Pose& T_cam_target_meas,
                                     const Eigen::Matrix<double, 6, 1>& sigma,
                                     RobustLoss loss) {
    return new ceres::AutoDiffCostFunction<StationPoseResidual, 6, 4, 3, 4, 3>(
        new StationPoseResidual(C, T_cam_target_meas, sigma, loss));
  }

  Pose C_;
  Pose meas_;
  Eigen::Matrix<double, 6, 1> inv_sigma_;
  RobustLoss loss_;
};

}  // namespace rigcal
