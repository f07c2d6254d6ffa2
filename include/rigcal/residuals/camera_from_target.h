// The camera-from-target composition every corner residual uses (DESIGN.md frames):
//   T_base_cam   = T_base_tool * T_tool_cam:        q_bc = q_bt q_tc,  p_bc = q_bt p_tc + p_bt
//   T_cam_target = T_base_cam^-1 * T_base_target:   q_ct = q_bc^* q_bg, p_ct = q_bc^* (p_bg - p_bc)
// Quaternions as Eigen's; templated for Ceres' Jets. The Pose overload is the same arithmetic on doubles.
#pragma once

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"

namespace rigcal {

template <typename T>
void CameraFromTarget(const Quat<T>& q_bt,
                      const Vec3<T>& p_bt,
                      const Quat<T>& q_tc,
                      const Vec3<T>& p_tc,
                      const Quat<T>& q_bg,
                      const Vec3<T>& p_bg,
                      Quat<T>* q_ct,
                      Vec3<T>* p_ct) {
  const Quat<T> q_bc = q_bt * q_tc;
  const Vec3<T> p_bc = q_bt * p_tc + p_bt;
  *q_ct = q_bc.conjugate() * q_bg;
  *p_ct = q_bc.conjugate() * (p_bg - p_bc);
}

inline Pose CameraFromTarget(const Pose& T_base_tool, const Pose& T_tool_cam, const Pose& T_base_target) {
  Eigen::Quaterniond q;
  Eigen::Vector3d p;
  CameraFromTarget<double>(T_base_tool.q, T_base_tool.p, T_tool_cam.q, T_tool_cam.p, T_base_target.q, T_base_target.p,
                           &q, &p);
  return Pose(q, p);
}

}  // namespace rigcal
