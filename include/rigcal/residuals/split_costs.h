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
// [q0 q1 q2 q3 p0 p1 p2 p3 t], the same figures as SplineStageAutodiff, in closed form (split_costs.cc):
//   the relative rotations d_j = Log(q_j^-1 q_j+1) and their Jacobians over their two knots (LogQWithJacobian);
//   the rotation recursion of RotationRecursion (q, w, alpha) carried with its Jacobian over
//   z = [q0, d_0, d_1, d_2, t] (14 columns) through each factor Exp(b_j d_j);
//   the position part, linear in the knots: p = p0 + sum_j b_j (p_j+1 - p_j) and its u-derivatives;
// joined by the chain rule (q0 enters directly and through d_0).
void SplineStage(double const* const* knots, double t, double t_segment, double inv_dt, int derivatives,
                 double* state, double* jac);

// Scatters dr/dstate (m x kStateSize, row-major, rows `stride` apart) * dstate/d[knots, t] into the
// knot Jacobians (ambient, row-major) and returns dr/dt in drdt (m).
// The knot blocks' sizes and first columns among the kKnotVars knot variables.
constexpr int kKnotSize[8] = {4, 4, 4, 4, 3, 3, 3, 3};
constexpr int kKnotOffset[8] = {0, 4, 8, 12, 16, 19, 22, 25};

inline void ChainKnots(int m, const double* dr_dstate, const double* dstate, double** jacobians, double* drdt,
                       int stride = kStateSize) {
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
  ImuResidual& residual() { return f_; }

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
  ImageResidual& residual() { return f_; }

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
  RobotPoseResidual& residual() { return f_; }

 private:
  RobotPoseResidual f_;
};

}  // namespace rigcal
