// Faster cost functions for the image and IMU residuals: the same models as
// ImageResidual / ImuResidual (their functors are the reference), with the
// derivatives split by the chain rule into
//   stage 1: the spline state from the 8 knot blocks and the time t,
//            autodiff over 28 + 1 variables (ceres::Jet<double, 29>);
//   stage 2: the measurement prediction from that state and the calibration
//            blocks, autodiff over the state and the calibration only;
//   J_knots = dr/dstate * dstate/dknots,  J_clock = dr/dstate * dstate/dt * dt/dclock,
//   dt/dclock = [1, t_true, -(1 + drift)] (camera; IMU: [1, t_pc, 0]) from clock.h.
// The spline state is carried once per block instead of through every
// calibration derivative, which roughly halves the Jacobian time.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/jet.h>

#include <algorithm>
#include <vector>

#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/imu_residual.h"
#include "rigcal/residuals/robot_pose_residual.h"

namespace rigcal {

namespace split_detail {

constexpr int kKnotVars = 28;  // 4 quaternions (4) + 4 positions (3)
using J1 = ceres::Jet<double, kKnotVars + 1>;

// State layout: q (x y z w) 0..3, p 4..6, a 7..9, w 10..12, alpha 13..15.
constexpr int kStateSize = 16;

// The spline state without derivatives (a cost evaluated without Jacobians).
inline void SplineState(double const* const* knots, double t, double t_segment, double inv_dt, int derivatives,
                        double* state) {
  const double* qs[4] = {knots[0], knots[1], knots[2], knots[3]};
  const double* ps[4] = {knots[4], knots[5], knots[6], knots[7]};
  SplineSample<double> s;
  EvaluateSplineSegment(qs, ps, (t - t_segment) * inv_dt, inv_dt, derivatives, &s);
  const double out[kStateSize] = {s.q.x(), s.q.y(), s.q.z(), s.q.w(), s.p.x(), s.p.y(), s.p.z(), s.a.x(),
                                  s.a.y(), s.a.z(), s.w.x(), s.w.y(), s.w.z(), s.alpha.x(), s.alpha.y(), s.alpha.z()};
  for (int r = 0; r < kStateSize; ++r) state[r] = out[r];
}

// The reference for SplineStage: the spline state and its Jacobian by autodiff over all 29 variables at once
// (tests/solver/split_costs_test.cc compares the two).
inline void SplineStageAutodiff(double const* const* knots, double t, double t_segment, double inv_dt,
                                int derivatives, double* state, double* jac) {
  J1 kq[4][4], kp[4][3];
  int v = 0;
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 4; ++i) kq[k][i] = J1(knots[k][i], v++);
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 3; ++i) kp[k][i] = J1(knots[4 + k][i], v++);
  const J1 tj(t, kKnotVars);
  const J1 u = (tj - J1(t_segment)) * J1(inv_dt);
  const J1* qs[4] = {kq[0], kq[1], kq[2], kq[3]};
  const J1* ps[4] = {kp[0], kp[1], kp[2], kp[3]};
  SplineSample<J1> s;
  EvaluateSplineSegment(qs, ps, u, inv_dt, derivatives, &s);
  const J1 out[kStateSize] = {s.q.x(), s.q.y(), s.q.z(), s.q.w(), s.p.x(), s.p.y(), s.p.z(), s.a.x(),
                              s.a.y(), s.a.z(), s.w.x(), s.w.y(), s.w.z(), s.alpha.x(), s.alpha.y(), s.alpha.z()};
  for (int r = 0; r < kStateSize; ++r) {
    state[r] = out[r].a;
    for (int c = 0; c <= kKnotVars; ++c) jac[r * (kKnotVars + 1) + c] = out[r].v[c];
  }
}

// Evaluates the spline state and its Jacobian (kStateSize x 29, row-major) w.r.t.
// [q0 q1 q2 q3 p0 p1 p2 p3 t], the same figures as SplineStageAutodiff with less work:
//   the relative rotations d_j = Log(q_j^-1 q_j+1) by autodiff over their two knots (8 variables each);
//   the rotation recursion of EvaluateSplineSegment (q, w, alpha) by autodiff over [q0, d_0, d_1, d_2, t] (14);
//   the position part, linear in the knots, in closed form: p = p0 + sum_j b_j (p_j+1 - p_j) and its u-derivatives;
// joined by the chain rule (q0 enters directly and through d_0).
inline void SplineStage(double const* const* knots, double t, double t_segment, double inv_dt, int derivatives,
                        double* state, double* jac) {
  using J8 = ceres::Jet<double, 8>;
  using J14 = ceres::Jet<double, 14>;
  constexpr int kCols = kKnotVars + 1;
  std::fill(jac, jac + kStateSize * kCols, 0.0);
  // Relative rotations and d d_j / d[q_j, q_j+1].
  double dval[3][3], dgrad[3][3][8];
  for (int j = 0; j < 3; ++j) {
    J8 qa[4], qb[4];
    for (int i = 0; i < 4; ++i) {
      qa[i] = J8(knots[j][i], i);
      qb[i] = J8(knots[j + 1][i], 4 + i);
    }
    const Vec3<J8> d = LogQ(Quat<J8>(QuatFromArray<J8>(qa).conjugate() * QuatFromArray<J8>(qb)));
    for (int r = 0; r < 3; ++r) {
      dval[j][r] = d[r].a;
      for (int c = 0; c < 8; ++c) dgrad[j][r][c] = d[r].v[c];
    }
  }
  // Rotation recursion over z = [q0 (0..3), d_0 (4..6), d_1 (7..9), d_2 (10..12), t (13)].
  const J14 tj(t, 13);
  const J14 u = (tj - J14(t_segment)) * J14(inv_dt);
  J14 b[3], db[3], ddb[3];
  CumulativeBasis(u, b, db, ddb);
  const J14 idt(inv_dt);
  J14 q0[4];
  for (int i = 0; i < 4; ++i) q0[i] = J14(knots[0][i], i);
  Vec3<J14> d[3];
  for (int j = 0; j < 3; ++j)
    for (int r = 0; r < 3; ++r) d[j][r] = J14(dval[j][r], 4 + 3 * j + r);
  Quat<J14> rq;
  Vec3<J14> w, al;
  RotationRecursion(QuatFromArray<J14>(q0), d, b, db, ddb, idt, derivatives, &rq, &w, &al);
  const int rot_rows[10] = {0, 1, 2, 3, 10, 11, 12, 13, 14, 15};
  const J14 rot[10] = {rq.x(), rq.y(), rq.z(), rq.w(), w.x(), w.y(), w.z(), al.x(), al.y(), al.z()};
  for (int k = 0; k < 10; ++k) {
    const int row = rot_rows[k];
    const J14& o = rot[k];
    state[row] = o.a;
    double* jr = jac + row * kCols;
    for (int i = 0; i < 4; ++i) jr[i] += o.v[i];  // q0 directly
    for (int j = 0; j < 3; ++j)
      for (int r = 0; r < 3; ++r) {
        const double g = o.v[4 + 3 * j + r];
        if (g == 0.0) continue;
        for (int i = 0; i < 4; ++i) {
          jr[4 * j + i] += g * dgrad[j][r][i];            // through q_j
          jr[4 * (j + 1) + i] += g * dgrad[j][r][4 + i];  // through q_j+1
        }
      }
    jr[kKnotVars] = o.v[13];
  }
  // Position and acceleration: coefficients of the four knot positions, and their t-derivatives.
  const double uu = (t - t_segment) * inv_dt;
  double bv[3], dbv[3], ddbv[3];
  CumulativeBasis(uu, bv, dbv, ddbv);
  const double dddbv[3] = {1.0, -2.0, 1.0};  // d/du of ddb
  const double cp[4] = {1.0 - bv[0], bv[0] - bv[1], bv[1] - bv[2], bv[2]};
  const double s2 = inv_dt * inv_dt;
  const double ca[4] = {-ddbv[0] * s2, (ddbv[0] - ddbv[1]) * s2, (ddbv[1] - ddbv[2]) * s2, ddbv[2] * s2};
  Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(knots[4]), vel = Eigen::Vector3d::Zero(),
                  acc = Eigen::Vector3d::Zero(), jerk = Eigen::Vector3d::Zero();
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d dp = Eigen::Map<const Eigen::Vector3d>(knots[5 + j]) - Eigen::Map<const Eigen::Vector3d>(knots[4 + j]);
    p += bv[j] * dp;
    vel += (dbv[j] * inv_dt) * dp;
    acc += (ddbv[j] * s2) * dp;
    jerk += (dddbv[j] * s2 * inv_dt) * dp;
  }
  for (int r = 0; r < 3; ++r) {
    state[4 + r] = p[r];
    state[7 + r] = derivatives >= 2 ? acc[r] : 0.0;
    for (int k = 0; k < 4; ++k) {
      jac[(4 + r) * kCols + 16 + 3 * k + r] = cp[k];
      if (derivatives >= 2) jac[(7 + r) * kCols + 16 + 3 * k + r] = ca[k];
    }
    jac[(4 + r) * kCols + kKnotVars] = vel[r];
    if (derivatives >= 2) jac[(7 + r) * kCols + kKnotVars] = jerk[r];
  }
}

// Scatters dr/dstate (m x kStateSize, row-major, rows `stride` apart) * dstate/d[knots, t] into the
// knot Jacobians (ambient, row-major) and returns dr/dt in drdt (m).
inline void ChainKnots(int m, const double* dr_dstate, const double* dstate, double** jacobians, double* drdt,
                       int stride = kStateSize) {
  static const int kKnotSize[8] = {4, 4, 4, 4, 3, 3, 3, 3};
  static const int kKnotOffset[8] = {0, 4, 8, 12, 16, 19, 22, 25};
  for (int i = 0; i < m; ++i) {
    double row[kKnotVars + 1] = {0};
    for (int sidx = 0; sidx < kStateSize; ++sidx) {
      const double g = dr_dstate[i * stride + sidx];
      if (g == 0.0) continue;
      const double* js = dstate + sidx * (kKnotVars + 1);
      for (int c = 0; c <= kKnotVars; ++c) row[c] += g * js[c];
    }
    for (int b = 0; b < 8; ++b)
      if (jacobians && jacobians[b])
        for (int k = 0; k < kKnotSize[b]; ++k) jacobians[b][i * kKnotSize[b] + k] = row[kKnotOffset[b] + k];
    drdt[i] = row[kKnotVars];
  }
}

}  // namespace split_detail

// Parameter blocks exactly as ImuResidual (18 blocks).
class ImuCost : public ceres::CostFunction {
 public:
  explicit ImuCost(const ImuResidual& f) : f_(f) {
    set_num_residuals(6);
    for (int s : {4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3, 9, 3, 6, 3, 2, 3}) mutable_parameter_block_sizes()->push_back(s);
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override;

 private:
  ImuResidual f_;
};

// Parameter blocks exactly as ImageResidual (14 blocks).
class ImageCost : public ceres::CostFunction {
 public:
  explicit ImageCost(const ImageResidual& f) : f_(f) {
    set_num_residuals(f.num_residuals());
    for (int s : {4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3, kNumIntrinsics, 3}) mutable_parameter_block_sizes()->push_back(s);
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override;

 private:
  ImageResidual f_;
};

// Parameter blocks exactly as RobotPoseResidual (the 8 knot blocks): the spline stage (pose only), then the
// residual by autodiff over the pose's 7 entries.
class RobotPoseCost : public ceres::CostFunction {
 public:
  explicit RobotPoseCost(const RobotPoseResidual& f) : f_(f) {
    set_num_residuals(6);
    for (int s : {4, 4, 4, 4, 3, 3, 3, 3}) mutable_parameter_block_sizes()->push_back(s);
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override;

 private:
  RobotPoseResidual f_;
};

}  // namespace rigcal
