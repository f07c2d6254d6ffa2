#include "rigcal/residuals/split_costs.h"

namespace rigcal {

using split_detail::kKnotVars;
using split_detail::kStateSize;

namespace {

using Mat34 = Eigen::Matrix<double, 3, 4>;

// R(q) v, or R(q)^T v when transpose, for Eigen's toRotationMatrix polynomial of q = (x y z w) in memory
// (R v = v + 2 w (u x v) + 2 (u (u.v) - |u|^2 v), u = (x, y, z); the transpose flips the sign of w's term),
// and its derivative w.r.t. q's four stored entries, valid for any q, unit or not, as autodiff's.
Eigen::Vector3d RotateWithJacobian(const double* q, const Eigen::Vector3d& v, bool transpose, Mat34* J) {
  const Eigen::Vector3d u(q[0], q[1], q[2]);
  const double w = transpose ? -q[3] : q[3];
  const Eigen::Vector3d uxv = u.cross(v);
  const double uv = u.dot(v);
  Eigen::Matrix3d Ju = 2.0 * (uv * Eigen::Matrix3d::Identity() + u * v.transpose() - 2.0 * v * u.transpose());
  Ju -= (2.0 * w) * Hat<double>(v);
  J->leftCols<3>() = Ju;
  J->col(3) = (transpose ? -2.0 : 2.0) * uxv;
  return v + (2.0 * w) * uxv + 2.0 * (u * uv - u.squaredNorm() * v);
}

Eigen::Matrix3d RotationOf(const double* q) { return QuatFromArray(q).toRotationMatrix(); }

// The robust loss's rescaling of one whitened triad and its 3 x 3 Jacobian (RobustLoss::Apply by autodiff over
// the three entries only).
void LossWithJacobian(const RobustLoss& loss, double* r, Eigen::Matrix3d* L) {
  using J3 = ceres::Jet<double, 3>;
  J3 rj[3] = {J3(r[0], 0), J3(r[1], 1), J3(r[2], 2)};
  loss.Apply(rj, 3);
  for (int i = 0; i < 3; ++i) {
    r[i] = rj[i].a;
    L->row(i) = rj[i].v.transpose();
  }
}

}  // namespace

bool ImuCost::Evaluate(double const* const* x, double* residuals, double** jacobians) const {
  double dt_dclock[3];
  const double t = f_.Time(x[17], dt_dclock);
  double state[kStateSize], dstate[kStateSize * (kKnotVars + 1)];
  if (!jacobians) {
    split_detail::SplineState(x, t, f_.t_segment(), f_.inv_dt(), 2, state);
    return f_.FromState(state, x[8], x[9], x[10], x[11], x[12], x[13], x[14], x[15], x[16], residuals);
  }
  split_detail::SplineStage(x, t, f_.t_segment(), f_.inv_dt(), 2, state, dstate);
  // Stage 2a in closed form: kin = [w_imu, f_imu] (ImuResidual::Kinematics) and its Jacobian over the state (16)
  // and the extrinsics q_tc 4, p_tc 3, q_ci 4, p_ci 3, tilt 2 (columns 16..31):
  //   w_imu = R_ci^T R_tc^T w;  r = R_tc p_ci + p_tc;  c = alpha x r + w x (w x r);
  //   f_imu = R_ci^T R_tc^T R^T (a - g + R c).
  using Vec = Eigen::Vector3d;
  using Mat = Eigen::Matrix3d;
  const double* q = state;
  const Vec a(state[7], state[8], state[9]), w(state[10], state[11], state[12]), al(state[13], state[14], state[15]);
  const double *q_tc = x[8], *p_tc = x[9], *q_ci = x[10], *p_ci = x[11], *tilt = x[16];
  const Mat R = RotationOf(q), Rtc = RotationOf(q_tc), Rci = RotationOf(q_ci);
  const Mat A = Rci.transpose() * Rtc.transpose();
  Eigen::Matrix<double, 6, 32> Jk = Eigen::Matrix<double, 6, 32>::Zero();
  constexpr int kQ = 0, kA = 7, kW = 10, kAl = 13, kQtc = 16, kPtc = 20, kQci = 23, kPci = 27, kTilt = 30;
  Mat34 J;
  const Vec yw = RotateWithJacobian(q_tc, w, true, &J);  // R_tc^T w
  const Vec w_imu = Rci.transpose() * yw;
  Jk.block<3, 4>(0, kQtc) = Rci.transpose() * J;
  RotateWithJacobian(q_ci, yw, true, &J);
  Jk.block<3, 4>(0, kQci) = J;
  Jk.block<3, 3>(0, kW) = A;
  Mat34 Jr_qtc;
  const Vec r = RotateWithJacobian(q_tc, Eigen::Map<const Vec>(p_ci), false, &Jr_qtc) + Eigen::Map<const Vec>(p_tc);
  const Vec c = al.cross(r) + w.cross(w.cross(r));
  const Mat dc_dr = Hat<double>(al) + Hat<double>(w) * Hat<double>(w);
  const Mat dc_dw = w.dot(r) * Mat::Identity() + w * r.transpose() - 2.0 * r * w.transpose();
  using J2 = ceres::Jet<double, 2>;
  const J2 tj[2] = {J2(tilt[0], 0), J2(tilt[1], 1)};
  const Vec3<J2> gj = GravityFromTilt(tj, f_.gravity());
  const Vec g(gj[0].a, gj[1].a, gj[2].a);
  Eigen::Matrix<double, 3, 2> dg;
  for (int i = 0; i < 3; ++i) dg.row(i) = gj[i].v.transpose();
  // f_imu = A R^T (a - g + R c), as ImuKinematics forms it: R^T R = I only for a unit q, and autodiff's ambient
  // Jacobians (the reference) keep the difference along q's radial direction.
  Mat34 Jrc, Jy2;
  const Vec Rc = RotateWithJacobian(q, c, false, &Jrc);
  const Vec y2 = RotateWithJacobian(q, a - g + Rc, true, &Jy2);  // R^T (a - g + R c)
  const Vec y3 = Rtc.transpose() * y2;
  const Mat ARt = A * R.transpose();
  const Mat ARtR = ARt * R;
  Jk.block<3, 4>(3, kQ) = A * Jy2 + ARt * Jrc;
  Jk.block<3, 3>(3, kA) = ARt;
  Jk.block<3, 3>(3, kW) = ARtR * dc_dw;
  Jk.block<3, 3>(3, kAl) = -ARtR * Hat<double>(r);
  const Mat A_dcdr = ARtR * dc_dr;
  RotateWithJacobian(q_tc, y2, true, &J);
  Jk.block<3, 4>(3, kQtc) = Rci.transpose() * J + A_dcdr * Jr_qtc;
  Jk.block<3, 3>(3, kPtc) = A_dcdr;
  RotateWithJacobian(q_ci, y3, true, &J);
  const Vec f_imu = Rci.transpose() * y3;
  Jk.block<3, 4>(3, kQci) = J;
  Jk.block<3, 3>(3, kPci) = A_dcdr * Rtc;
  Jk.block<3, 2>(3, kTilt) = -ARt * dg;
  // Stage 2b in closed form: the whitened residuals (ImuResidual::Sensor), the loss's 3 x 3 Jacobian per triad.
  const double *Mg = x[12], *bg = x[13], *Ma = x[14], *ba = x[15];
  const Mat Mgm = GyroMatrix(Mg), Mam = AccelMatrix(Ma);
  const Vec wp = Mgm * w_imu + Eigen::Map<const Vec>(bg), ap = Mam * f_imu + Eigen::Map<const Vec>(ba);
  for (int i = 0; i < 3; ++i) {
    residuals[i] = (wp[i] - f_.gyro()[i]) * f_.w_gyro();
    residuals[3 + i] = (ap[i] - f_.accel()[i]) * f_.w_accel();
  }
  Mat Lg, La;
  LossWithJacobian(f_.gyro_loss(), residuals, &Lg);
  LossWithJacobian(f_.accel_loss(), residuals + 3, &La);
  Lg *= f_.w_gyro();
  La *= f_.w_accel();
  Eigen::Matrix<double, 6, 6> dr_dkin = Eigen::Matrix<double, 6, 6>::Zero();
  dr_dkin.topLeftCorner<3, 3>() = Lg * Mgm;
  dr_dkin.bottomRightCorner<3, 3>() = La * Mam;
  const Eigen::Matrix<double, 6, 32, Eigen::RowMajor> dr = dr_dkin * Jk;
  double drdt[6];
  split_detail::ChainKnots(6, dr.data(), dstate, jacobians, drdt, 32);
  static const int kExtBlocks[5] = {8, 9, 10, 11, 16};
  static const int kExtSizes[5] = {4, 3, 4, 3, 2};
  int off = kStateSize;
  for (int b = 0; b < 5; ++b) {
    if (jacobians[kExtBlocks[b]])
      for (int i = 0; i < 6; ++i)
        for (int c2 = 0; c2 < kExtSizes[b]; ++c2) jacobians[kExtBlocks[b]][i * kExtSizes[b] + c2] = dr(i, off + c2);
    off += kExtSizes[b];
  }
  if (double* j = jacobians[12])  // gyro M, row-major: d r_g / d M[k][l] = Lg[:, k] w_imu[l]
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) j[i * 9 + 3 * k + l] = i < 3 ? Lg(i, k) * w_imu[l] : 0.0;
  if (double* j = jacobians[13])
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 3; ++k) j[i * 3 + k] = i < 3 ? Lg(i, k) : 0.0;
  if (double* j = jacobians[14]) {  // accel M: M00 M10 M11 M20 M21 M22
    static const int kRow[6] = {0, 1, 1, 2, 2, 2}, kCol[6] = {0, 0, 1, 0, 1, 2};
    for (int i = 0; i < 6; ++i)
      for (int e = 0; e < 6; ++e) j[i * 6 + e] = i >= 3 ? La(i - 3, kRow[e]) * f_imu[kCol[e]] : 0.0;
  }
  if (double* j = jacobians[15])
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 3; ++k) j[i * 3 + k] = i >= 3 ? La(i - 3, k) : 0.0;
  if (jacobians[17])
    for (int i = 0; i < 6; ++i)
      for (int c2 = 0; c2 < 3; ++c2) jacobians[17][i * 3 + c2] = drdt[i] * dt_dclock[c2];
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
