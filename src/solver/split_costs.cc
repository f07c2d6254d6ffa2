#include "rigcal/residuals/split_costs.h"

namespace rigcal {

using split_detail::kKnotVars;
using split_detail::kStateSize;

bool ImuCost::Evaluate(double const* const* x, double* residuals, double** jacobians) const {
  double dt_dclock[3];
  const double t = f_.Time(x[17], dt_dclock);
  double state[kStateSize], dstate[kStateSize * (kKnotVars + 1)];
  if (!jacobians) {
    split_detail::SplineState(x, t, f_.t_segment(), f_.inv_dt(), 2, state);
    return f_.FromState(state, x[8], x[9], x[10], x[11], x[12], x[13], x[14], x[15], x[16], residuals);
  }
  split_detail::SplineStage(x, t, f_.t_segment(), f_.inv_dt(), 2, state, dstate);
  // Stage 2a: the IMU's kinematics kin = [w_imu, f_imu] (6) by autodiff over the state (16) and q_tc 4, p_tc 3,
  // q_ci 4, p_ci 3, tilt 2 (32 variables).
  constexpr int kExt = 16, kA = kStateSize + kExt;
  using JA = ceres::Jet<double, kA>;
  JA ja[kA];
  for (int i = 0; i < kStateSize; ++i) ja[i] = JA(state[i], i);
  static const int kExtBlocks[5] = {8, 9, 10, 11, 16};
  static const int kExtSizes[5] = {4, 3, 4, 3, 2};
  const JA* ext[5];
  {
    int v = kStateSize;
    for (int b = 0; b < 5; ++b) {
      ext[b] = ja + v;
      for (int i = 0; i < kExtSizes[b]; ++i, ++v) ja[v] = JA(x[kExtBlocks[b]][i], v);
    }
  }
  JA kin[6];
  f_.Kinematics(ja, ext[0], ext[1], ext[2], ext[3], ext[4], kin);
  // Stage 2b: the residuals by autodiff over kin (6) and Mg 9, bg 3, Ma 6, ba 3 (27 variables).
  constexpr int kB = 6 + 21;
  using JB = ceres::Jet<double, kB>;
  JB jb[kB];
  for (int i = 0; i < 6; ++i) jb[i] = JB(kin[i].a, i);
  static const int kSensorSizes[4] = {9, 3, 6, 3};
  const JB* sensor[4];
  {
    int v = 6;
    for (int b = 0; b < 4; ++b) {
      sensor[b] = jb + v;
      for (int i = 0; i < kSensorSizes[b]; ++i, ++v) jb[v] = JB(x[12 + b][i], v);
    }
  }
  JB r[6];
  if (!f_.Sensor(jb, sensor[0], sensor[1], sensor[2], sensor[3], r)) return false;
  // Chain: dr/d[state, extrinsics] = dr/dkin dkin/d[state, extrinsics]; the sensor blocks directly.
  double dr_dstate[6 * kStateSize] = {0}, dr_dext[6 * kExt] = {0}, drdt[6];
  for (int i = 0; i < 6; ++i) {
    residuals[i] = r[i].a;
    for (int c = 0; c < 6; ++c) {
      const double g = r[i].v[c];
      if (g == 0.0) continue;
      for (int sidx = 0; sidx < kStateSize; ++sidx) dr_dstate[i * kStateSize + sidx] += g * kin[c].v[sidx];
      for (int e = 0; e < kExt; ++e) dr_dext[i * kExt + e] += g * kin[c].v[kStateSize + e];
    }
  }
  split_detail::ChainKnots(6, dr_dstate, dstate, jacobians, drdt);
  int off = 0;
  for (int b = 0; b < 5; ++b) {
    if (jacobians[kExtBlocks[b]])
      for (int i = 0; i < 6; ++i)
        for (int c = 0; c < kExtSizes[b]; ++c)
          jacobians[kExtBlocks[b]][i * kExtSizes[b] + c] = dr_dext[i * kExt + off + c];
    off += kExtSizes[b];
  }
  off = 6;
  for (int b = 0; b < 4; ++b) {
    if (jacobians[12 + b])
      for (int i = 0; i < 6; ++i)
        for (int c = 0; c < kSensorSizes[b]; ++c) jacobians[12 + b][i * kSensorSizes[b] + c] = r[i].v[off + c];
    off += kSensorSizes[b];
  }
  if (jacobians[17])
    for (int i = 0; i < 6; ++i)
      for (int c = 0; c < 3; ++c) jacobians[17][i * 3 + c] = drdt[i] * dt_dclock[c];
  return true;
}

bool ImageCost::Evaluate(double const* const* x, double* residuals, double** jacobians) const {
  double dt_dclock[3];
  const double t = f_.Time(x[13], dt_dclock);
  double state[kStateSize], dstate[kStateSize * (kKnotVars + 1)];
  const int m = num_residuals();
  if (!jacobians) {
    split_detail::SplineState(x, t, f_.t_segment(), f_.inv_dt(), 0, state);
    return f_.FromState(state, x[8], x[9], x[10], x[11], x[12], residuals);
  }
  split_detail::SplineStage(x, t, f_.t_segment(), f_.inv_dt(), 0, state, dstate);
  // Stage 2a, once per image: T_cam_target (7) by autodiff over the pose state (7) and q_tc 4, p_tc 3, q_bt 4,
  // p_bt 3 (21 variables).
  constexpr int kPose = 7, kExt = 14, kA = kPose + kExt;
  using JA = ceres::Jet<double, kA>;
  JA ja[kA];
  for (int i = 0; i < kPose; ++i) ja[i] = JA(state[i], i);
  static const int kExtSizes[4] = {4, 3, 4, 3};
  {
    int v = kPose;
    for (int b = 0; b < 4; ++b)
      for (int i = 0; i < kExtSizes[b]; ++i, ++v) ja[v] = JA(x[8 + b][i], v);
  }
  JA q_ct[4], p_ct[3];
  f_.CameraPose(ja, ja + 7, ja + 11, ja + 14, ja + 18, q_ct, p_ct);
  const JA ct[7] = {q_ct[0], q_ct[1], q_ct[2], q_ct[3], p_ct[0], p_ct[1], p_ct[2]};
  // Stage 2b, per corner: the residuals by autodiff over T_cam_target (7) and the intrinsics (9).
  constexpr int kB = 7 + kNumIntrinsics;
  using JB = ceres::Jet<double, kB>;
  JB jb[kB];
  for (int i = 0; i < 7; ++i) jb[i] = JB(ct[i].a, i);
  for (int i = 0; i < kNumIntrinsics; ++i) jb[7 + i] = JB(x[12][i], 7 + i);
  std::vector<JB> r(m);
  if (!f_.Corners(jb, jb + 4, jb + 7, r.data())) return false;
  // Chain: dr/d[pose, extrinsics] = dr/dT_ct dT_ct/d[pose, extrinsics]; the intrinsics directly.
  std::vector<double> dr_dstate(static_cast<size_t>(m) * kStateSize, 0.0), drdt(m);
  std::vector<double> dr_dext(static_cast<size_t>(m) * kExt, 0.0);
  for (int i = 0; i < m; ++i) {
    residuals[i] = r[i].a;
    for (int c = 0; c < 7; ++c) {
      const double g = r[i].v[c];
      if (g == 0.0) continue;
      const double* d = ct[c].v.data();
      for (int sidx = 0; sidx < kPose; ++sidx) dr_dstate[i * kStateSize + sidx] += g * d[sidx];
      for (int e = 0; e < kExt; ++e) dr_dext[i * kExt + e] += g * d[kPose + e];
    }
  }
  split_detail::ChainKnots(m, dr_dstate.data(), dstate, jacobians, drdt.data());
  int off = 0;
  for (int b = 0; b < 4; ++b) {
    if (jacobians[8 + b])
      for (int i = 0; i < m; ++i)
        for (int c = 0; c < kExtSizes[b]; ++c) jacobians[8 + b][i * kExtSizes[b] + c] = dr_dext[i * kExt + off + c];
    off += kExtSizes[b];
  }
  if (jacobians[12])
    for (int i = 0; i < m; ++i)
      for (int c = 0; c < kNumIntrinsics; ++c) jacobians[12][i * kNumIntrinsics + c] = r[i].v[7 + c];
  if (jacobians[13])
    for (int i = 0; i < m; ++i)
      for (int c = 0; c < 3; ++c) jacobians[13][i * 3 + c] = drdt[i] * dt_dclock[c];
  return true;
}

bool RobotPoseCost::Evaluate(double const* const* x, double* residuals, double** jacobians) const {
  // The robot's stamp is the spline's time: t = u on a unit segment (no clock block).
  double state[kStateSize];
  if (!jacobians) {
    split_detail::SplineState(x, f_.u(), 0.0, 1.0, 0, state);
    return f_.FromState(state, state + 4, residuals);
  }
  double dstate[kStateSize * (kKnotVars + 1)];
  split_detail::SplineStage(x, f_.u(), 0.0, 1.0, 0, state, dstate);
  using J = ceres::Jet<double, 7>;
  J js[7];
  for (int i = 0; i < 7; ++i) js[i] = J(state[i], i);
  J r[6];
  if (!f_.FromState(js, js + 4, r)) return false;
  double dr_dstate[6 * kStateSize] = {0}, drdt[6];
  for (int i = 0; i < 6; ++i) {
    residuals[i] = r[i].a;
    for (int c = 0; c < 7; ++c) dr_dstate[i * kStateSize + c] = r[i].v[c];
  }
  split_detail::ChainKnots(6, dr_dstate, dstate, jacobians, drdt);
  return true;
}

}  // namespace rigcal
