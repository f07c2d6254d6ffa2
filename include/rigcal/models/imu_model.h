// IMU measurement model (DESIGN.md), templated on the scalar.
//
// Frames: base, tool (robot), cam, imu. r = p_tool_imu = R_tool_cam p_cam_imu + p_tool_cam
// is the IMU origin in the tool frame.
//
// Kinematics of the IMU origin (rigid body, body-frame rates of the tool):
//   p_base_imu(t) = p_base_tool(t) + R_base_tool(t) r
//   d2/dt2 p_base_imu = a_base_tool + R_base_tool (alpha x r + w x (w x r))
// where w, alpha are the tool's angular velocity and acceleration in the tool
// frame. The tangential term is +alpha x r; the seed's equation (3.1) writes
// it with a minus sign, which a central finite difference shows to be wrong
// (tests/models/imu_model_test.cc).
//
// Gyro:  w_meas = M_g * w_imu + b_g,   w_imu = R_cam_imu^T R_tool_cam^T w
// Accel: a_meas = M_a * R_base_imu^T (a_base_imu - g_base) + b_a
//   M_a lower-triangular [M00 0 0; M10 M11 0; M20 M21 M22] (6 parameters),
//   M_g full 3x3, row-major M00..M22 (9 parameters).
#pragma once

#include "rigcal/core/lie.h"

namespace rigcal {

// accel_M: 6 values M00, M10, M11, M20, M21, M22.
template <typename T>
Mat3<T> AccelMatrix(const T* m) {
  Mat3<T> M;
  M << m[0], T(0), T(0), m[1], m[2], T(0), m[3], m[4], m[5];
  return M;
}

// gyro_M: 9 values row-major.
template <typename T>
Mat3<T> GyroMatrix(const T* m) {
  Mat3<T> M;
  M << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  return M;
}

// Acceleration of a point fixed at r (tool frame) in base, from the tool's
// motion: a_tool (base frame, second derivative of p_base_tool), R_base_tool,
// w and alpha in the tool frame.
template <typename T>
Vec3<T> PointAcceleration(const Mat3<T>& R_base_tool, const Vec3<T>& a_base_tool, const Vec3<T>& w_tool,
                          const Vec3<T>& alpha_tool, const Vec3<T>& r) {
  return a_base_tool + R_base_tool * (alpha_tool.cross(r) + w_tool.cross(w_tool.cross(r)));
}

// The IMU's true angular rate w_imu and specific force f_imu in its own axes (PredictImu before the sensor model).
template <typename T>
void ImuKinematics(const Mat3<T>& R_base_tool, const Vec3<T>& a_base_tool, const Vec3<T>& w_tool,
                   const Vec3<T>& alpha_tool, const Mat3<T>& R_tool_cam, const Vec3<T>& p_tool_cam,
                   const Mat3<T>& R_cam_imu, const Vec3<T>& p_cam_imu, const Vec3<T>& g_base, Vec3<T>* w_imu,
                   Vec3<T>* f_imu) {
  const Mat3<T> R_tool_imu = R_tool_cam * R_cam_imu;
  const Vec3<T> r = R_tool_cam * p_cam_imu + p_tool_cam;
  *w_imu = R_tool_imu.transpose() * w_tool;
  const Vec3<T> a_imu_base = PointAcceleration(R_base_tool, a_base_tool, w_tool, alpha_tool, r);
  const Mat3<T> R_base_imu = R_base_tool * R_tool_imu;
  *f_imu = R_base_imu.transpose() * (a_imu_base - g_base);
}

// Predicted gyro and accelerometer readings.
//   R_base_tool, a_base_tool, w_tool, alpha_tool: the tool's state at the sample's instant
//   R_tool_cam, p_tool_cam, R_cam_imu, p_cam_imu: extrinsics
//   g_base: gravity vector in base (e.g. (0, 0, -9.81) for a level base)
template <typename T>
void PredictImu(const Mat3<T>& R_base_tool, const Vec3<T>& a_base_tool, const Vec3<T>& w_tool,
                const Vec3<T>& alpha_tool, const Mat3<T>& R_tool_cam, const Vec3<T>& p_tool_cam,
                const Mat3<T>& R_cam_imu, const Vec3<T>& p_cam_imu, const Mat3<T>& M_g, const Vec3<T>& b_g,
                const Mat3<T>& M_a, const Vec3<T>& b_a, const Vec3<T>& g_base, Vec3<T>* gyro, Vec3<T>* accel) {
  Vec3<T> w_imu, f_imu;
  ImuKinematics(R_base_tool, a_base_tool, w_tool, alpha_tool, R_tool_cam, p_tool_cam, R_cam_imu, p_cam_imu, g_base,
                &w_imu, &f_imu);
  *gyro = M_g * w_imu + b_g;
  *accel = M_a * f_imu + b_a;
}

// Gravity in base from the tilt of the base against the vertical:
// g_base = Exp([tilt_x, tilt_y, 0]) * (0, 0, -g).
template <typename T>
Vec3<T> GravityFromTilt(const T* tilt_xy, double magnitude) {
  const Vec3<T> phi(tilt_xy[0], tilt_xy[1], T(0));
  return ExpR(phi) * Vec3<T>(T(0), T(0), T(-magnitude));
}

}  // namespace rigcal
