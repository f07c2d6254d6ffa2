#include "rigcal/residuals/split_costs.h"

#include "rigcal/core/lie_jacobians.h"

namespace rigcal {

using split_detail::kKnotVars;
using split_detail::kStateSize;

namespace {

using Mat34 = Mat34d;

Eigen::Matrix3d RotationOf(const double* q) { return QuatFromArray(q).toRotationMatrix(); }

// The robust loss's rescaling of one whitened measurement of N entries (a triad, a corner) in place and its N x N
// Jacobian (RobustLoss::Apply by autodiff over the N entries only).
template <int N>
void LossWithJacobian(const RobustLoss& loss, double* r, Eigen::Matrix<double, N, N>* L) {
  using JN = ceres::Jet<double, N>;
  JN rj[N];
  for (int i = 0; i < N; ++i) rj[i] = JN(r[i], i);
  loss.Apply(rj, N);
  for (int i = 0; i < N; ++i) {
    r[i] = rj[i].a;
    L->row(i) = rj[i].v.transpose();
  }
}

}  // namespace

namespace split_detail {

void SplineStage(double const* const* knots, double t, double t_segment, double inv_dt, int derivatives,
                 double* state, double* jac) {
  constexpr int kCols = kKnotVars + 1;
  constexpr int kZ = 14;  // z = [q0 (0..3), d_0 (4..6), d_1 (7..9), d_2 (10..12), t (13)]
  using Vec = Eigen::Vector3d;
  using Vec4 = Eigen::Vector4d;
  std::fill(jac, jac + kStateSize * kCols, 0.0);
  // Relative rotations d_j = Log(q_j^* q_j+1) and d d_j / d[q_j, q_j+1] (3 x 8).
  const Eigen::Matrix4d conj = Eigen::Vector4d(-1, -1, -1, 1).asDiagonal();
  Vec d[3];
  Eigen::Matrix<double, 3, 8> dgrad[3];
  for (int j = 0; j < 3; ++j) {
    const Vec4 qa = Eigen::Map<const Vec4>(knots[j]), qb = Eigen::Map<const Vec4>(knots[j + 1]);
    const Vec4 qac = conj * qa;
    Mat34d JL;
    d[j] = LogQWithJacobian(QuatProduct(qac, qb), &JL);
    dgrad[j].leftCols<4>() = JL * QuatRight(qb) * conj;
    dgrad[j].rightCols<4>() = JL * QuatLeft(qac);
  }
  // The rotation recursion with its Jacobian over z.
  const double uu = (t - t_segment) * inv_dt;
  double b[3], db[3], ddb[3];
  CumulativeBasis(uu, b, db, ddb);
  const double dddb[3] = {1.0, -2.0, 1.0};  // d/du of ddb
  const double s1 = inv_dt, s2 = inv_dt * inv_dt, s3 = s2 * inv_dt;
  Vec4 r = Eigen::Map<const Vec4>(knots[0]);
  Eigen::Matrix<double, 4, kZ> Jr = Eigen::Matrix<double, 4, kZ>::Zero();
  Jr.leftCols<4>().setIdentity();
  Vec w = Vec::Zero(), al = Vec::Zero();
  Eigen::Matrix<double, 3, kZ> Jw = Eigen::Matrix<double, 3, kZ>::Zero(), Jal = Eigen::Matrix<double, 3, kZ>::Zero();
  for (int j = 0; j < 3; ++j) {
    const int cd = 4 + 3 * j;
    Mat43d JE;
    const Vec4 A = ExpQWithJacobian(b[j] * d[j], &JE);
    // dA/dz: through d_j (b_j I) and through t (d b_j / dt = b'_j / dt).
    Eigen::Matrix<double, 4, kZ> JA = Eigen::Matrix<double, 4, kZ>::Zero();
    JA.middleCols<3>(cd) = b[j] * JE;
    JA.col(13) = JE * ((db[j] * s1) * d[j]);
    Jr = QuatRight(A) * Jr + QuatLeft(r) * JA;
    r = QuatProduct(r, A);
    if (derivatives < 1) continue;
    const Eigen::Matrix3d At = QuatFromArray(A.data()).toRotationMatrix().transpose();
    Mat34d JwA;
    const Vec wr = RotateWithJacobian(A.data(), w, true, &JwA);  // A^T w
    const Eigen::Matrix<double, 3, kZ> Jwr = At * Jw + JwA * JA;
    const Vec dd = (db[j] * s1) * d[j];
    Eigen::Matrix<double, 3, kZ> Jdd = Eigen::Matrix<double, 3, kZ>::Zero();
    Jdd.middleCols<3>(cd).diagonal().setConstant(db[j] * s1);
    Jdd.col(13) = (ddb[j] * s2) * d[j];
    if (derivatives >= 2) {
      Mat34d JaA;
      const Vec alr = RotateWithJacobian(A.data(), al, true, &JaA);  // A^T alpha
      Eigen::Matrix<double, 3, kZ> Jn = At * Jal + JaA * JA + Hat<double>(wr) * Jdd - Hat<double>(dd) * Jwr;
      Jn.middleCols<3>(cd).diagonal().array() += ddb[j] * s2;
      Jn.col(13) += (dddb[j] * s3) * d[j];
      Jal = Jn;
      al = alr + (ddb[j] * s2) * d[j] + wr.cross(dd);
    }
    w = wr + dd;
    Jw = Jwr + Jdd;
  }
  // Rows [q (4), w (3), alpha (3)] of the state, each chained from z to the knots.
  Eigen::Matrix<double, 10, kZ, Eigen::RowMajor> Jrot;
  Jrot.topRows<4>() = Jr;
  Jrot.middleRows<3>(4) = Jw;
  Jrot.bottomRows<3>() = Jal;
  const double rot[10] = {r[0], r[1], r[2], r[3], w[0], w[1], w[2], al[0], al[1], al[2]};
  const int rot_rows[10] = {0, 1, 2, 3, 10, 11, 12, 13, 14, 15};
  const int nrot = derivatives >= 2 ? 10 : derivatives >= 1 ? 7 : 4;
  for (int k = 0; k < 10; ++k) state[rot_rows[k]] = k < nrot ? rot[k] : 0.0;
  for (int k = 0; k < nrot; ++k) {
    const double* o = Jrot.row(k).data();
    double* jr = jac + rot_rows[k] * kCols;
    for (int i = 0; i < 4; ++i) jr[i] += o[i];  // q0 directly
    for (int j = 0; j < 3; ++j)
      for (int rr = 0; rr < 3; ++rr) {
        const double g = o[4 + 3 * j + rr];
        if (g == 0.0) continue;
        for (int i = 0; i < 4; ++i) {
          jr[4 * j + i] += g * dgrad[j](rr, i);            // through q_j
          jr[4 * (j + 1) + i] += g * dgrad[j](rr, 4 + i);  // through q_j+1
        }
      }
    jr[kKnotVars] = o[13];
  }
  // Position and acceleration: coefficients of the four knot positions, and their t-derivatives.
  const double cp[4] = {1.0 - b[0], b[0] - b[1], b[1] - b[2], b[2]};
  const double ca[4] = {-ddb[0] * s2, (ddb[0] - ddb[1]) * s2, (ddb[1] - ddb[2]) * s2, ddb[2] * s2};
  Vec p = Eigen::Map<const Vec>(knots[4]), vel = Vec::Zero(), acc = Vec::Zero(), jerk = Vec::Zero();
  for (int j = 0; j < 3; ++j) {
    const Vec dp = Eigen::Map<const Vec>(knots[5 + j]) - Eigen::Map<const Vec>(knots[4 + j]);
    p += b[j] * dp;
    vel += (db[j] * s1) * dp;
    acc += (ddb[j] * s2) * dp;
    jerk += (dddb[j] * s3) * dp;
  }
  for (int rr = 0; rr < 3; ++rr) {
    state[4 + rr] = p[rr];
    state[7 + rr] = derivatives >= 2 ? acc[rr] : 0.0;
    for (int k = 0; k < 4; ++k) {
      jac[(4 + rr) * kCols + 16 + 3 * k + rr] = cp[k];
      if (derivatives >= 2) jac[(7 + rr) * kCols + 16 + 3 * k + rr] = ca[k];
    }
    jac[(4 + rr) * kCols + kKnotVars] = vel[rr];
    if (derivatives >= 2) jac[(7 + rr) * kCols + kKnotVars] = jerk[rr];
  }
}

}  // namespace split_detail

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
  // T_ct's Jacobian over everything the corners reach through it, once per image: D (7 x 45) = [dT_ct/d(knots, t)
  // (the pose's columns chained through the spline stage), dT_ct/d(extrinsics), dT_ct/d(clock)].
  constexpr int kT = kKnotVars, kE = kKnotVars + 1, kC = kE + kExt, kD = kC + 3;
  Eigen::Matrix<double, 7, kD, Eigen::RowMajor> D;
  {
    const Eigen::Map<const Eigen::Matrix<double, kStateSize, kKnotVars + 1, Eigen::RowMajor>> ds(dstate);
    for (int c = 0; c < 7; ++c) {
      const Eigen::Map<const Eigen::Matrix<double, 1, kA>> v(ct[c].v.data());
      D.row(c).head<kKnotVars + 1>() = v.head<kPose>() * ds.topRows<kPose>();
      D.row(c).segment<kExt>(kE) = v.tail<kExt>();
      for (int k = 0; k < 3; ++k) D(c, kC + k) = D(c, kT) * dt_dclock[k];
    }
  }
  // Stage 2b, per corner, in closed form: X = R(q_ct) P + p_ct, the projection's Jacobians (ProjectWithJacobian),
  // the whitened residual and the loss's 2 x 2 Jacobian, as ImageResidual::Corners forms them; then the corner's
  // rows over every block as dr/dT_ct D.
  const double qct[4] = {ct[0].a, ct[1].a, ct[2].a, ct[3].a};
  const Eigen::Vector3d pct(ct[4].a, ct[5].a, ct[6].a);
  const double* intr = x[12];
  const double w = f_.weight();
  double* jintr = jacobians[12];
  using split_detail::kKnotOffset;
  using split_detail::kKnotSize;
  for (int j = 0; j < m / 2; ++j) {
    Mat34 Jq;
    const Eigen::Vector3d X = RotateWithJacobian(qct, f_.point(j), false, &Jq) + pct;
    double uv[2], dX[6], dI[2 * kNumIntrinsics];
    if (!ProjectWithJacobian(f_.model(), intr, X, uv, dX, dI)) return false;
    double* rc = residuals + 2 * j;
    rc[0] = (uv[0] - f_.measured(j).x()) * w;
    rc[1] = (uv[1] - f_.measured(j).y()) * w;
    Eigen::Matrix2d L;
    LossWithJacobian(f_.loss(), rc, &L);
    L *= w;
    // dr/dT_ct (2 x 7): [L dX Jq, L dX]; dr/dintr = L dI.
    const Eigen::Matrix<double, 2, 3> LdX = L * Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(dX);
    Eigen::Matrix<double, 2, 7, Eigen::RowMajor> drct;
    drct.leftCols<4>() = LdX * Jq;
    drct.rightCols<3>() = LdX;
    if (jintr) {
      const Eigen::Map<const Eigen::Matrix<double, 2, kNumIntrinsics, Eigen::RowMajor>> dIm(dI);
      Eigen::Map<Eigen::Matrix<double, 2, kNumIntrinsics, Eigen::RowMajor>>(jintr + 2 * j * kNumIntrinsics) = L * dIm;
    }
    const Eigen::Matrix<double, 2, kD, Eigen::RowMajor> row = drct * D;
    for (int a = 0; a < 2; ++a) {
      const int i = 2 * j + a;
      for (int b = 0; b < 8; ++b)
        if (jacobians[b])
          for (int k = 0; k < kKnotSize[b]; ++k) jacobians[b][i * kKnotSize[b] + k] = row(a, kKnotOffset[b] + k);
      int off = kE;
      for (int b = 0; b < 4; ++b) {
        if (jacobians[8 + b])
          for (int c = 0; c < kExtSizes[b]; ++c) jacobians[8 + b][i * kExtSizes[b] + c] = row(a, off + c);
        off += kExtSizes[b];
      }
      if (jacobians[13])
        for (int c = 0; c < 3; ++c) jacobians[13][i * 3 + c] = row(a, kC + c);
    }
  }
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
  // The second stage in closed form: r_rot = Log(q_meas^-1 q) w_rot, r_pos = (p - p_meas) w_pos, each triad
  // through the loss (RobotPoseResidual::FromState).
  const Eigen::Quaterniond& qmi = f_.q_meas_inv();
  const Eigen::Vector4d qm(qmi.x(), qmi.y(), qmi.z(), qmi.w());
  Mat34 JL;
  const Eigen::Vector3d dr = LogQWithJacobian(QuatProduct(qm, Eigen::Map<const Eigen::Vector4d>(state)), &JL);
  for (int i = 0; i < 3; ++i) {
    residuals[i] = dr[i] * f_.w_rot();
    residuals[3 + i] = (state[4 + i] - f_.p_meas()[i]) * f_.w_pos();
  }
  Eigen::Matrix3d Lr, Lp;
  LossWithJacobian(f_.loss(), residuals, &Lr);
  LossWithJacobian(f_.loss(), residuals + 3, &Lp);
  Eigen::Matrix<double, 6, kStateSize, Eigen::RowMajor> dr_dstate = Eigen::Matrix<double, 6, kStateSize, Eigen::RowMajor>::Zero();
  dr_dstate.block<3, 4>(0, 0) = (f_.w_rot() * Lr) * JL * QuatLeft(qm);
  dr_dstate.block<3, 3>(3, 4) = f_.w_pos() * Lp;
  double drdt[6];
  split_detail::ChainKnots(6, dr_dstate.data(), dstate, jacobians, drdt);
  return true;
}

}  // namespace rigcal
