// The pose-only problem (configs/pose_only.yaml, format rigcal-pose-only-1): hand-eye, robot-world and the
// robot-PC clock offset from two pose streams, without corners or an IMU.
//
// Data: robot poses T_base_tool (continuous motion, robot clock) and camera-from-target poses T_cam_target_i
// from the camera's own target tracker (PC clock, Dataset::target_poses).
// Unknowns: T_tool_cam, T_base_target, clock.offset, optionally clock.drift (held at 0 by default).
// Model (DESIGN.md clock): t_robot = t_pc + offset + drift * t_pc (t_pc in s from the first camera pose) and
//   T_cam_target_pred_i = (T_base_tool(t_robot_i) * T_tool_cam)^-1 * T_base_target
// i.e. T_base_tool(t_i + offset) * T_tool_cam * T_cam_target_i = T_base_target for noise-free data.
// T_base_tool(t) is the uniform cumulative cubic B-spline of models/spline.h (PoseSpline), fitted to the robot
// poses by least squares (init.h FitSplineToRobot) and then held fixed: it is C2 in t, so the residual is
// differentiable in the offset everywhere (also across segment boundaries, where the segment is chosen anew
// at every evaluation), and with knots at twice the robot's sample period it follows the robot's poses to
// their noise while smoothing it (a piecewise slerp would be only C0 in t and its offset derivative would
// jump at every robot sample).
// Residual of camera pose i (6-vector, camera frame), whitened per component by sigma_k:
//   r_rot = Log(R_pred * R_meas^T)   [rad]   (R_meas = Exp(r_rot)^-1 R_pred: left perturbation, camera frame)
//   r_pos = p_pred - p_meas          [m]     (camera frame)
//   r_k / sigma_k, then the robust loss (optional) on the whitened 6-vector.
// Noise: per component (noise.model: per_axis, 3 rotation + 3 position sigmas) or per kind (isotropic: one
// rotation and one position sigma), estimated from the residuals a-posteriori unless configured:
//   sigma_k^2 = sum_i r_ik^2 / (N - n / 6)   (per_axis; isotropic pools the three axes: / (3 N - n / 2))
// with N camera poses used and n free parameters, iterated (re-weight, re-solve) until the sigmas settle.
// Covariance of (T_tool_cam, T_base_target, clock.offset[, clock.drift]): ceres::Covariance (DENSE_SVD) of the
// whitened problem = (J^T J)^-1 in the tangent space (rotation sigma = that of phi in R = Exp(phi) R_hat).
// The robot spline is held fixed, so the robot's own noise is not propagated (it is small against the
// camera tracker's). The white-noise covariance assumes independent camera poses; a tracker's errors are
// correlated in time, so covariance.method: hac gives the Newey-West (Bartlett kernel) sandwich instead:
//   Cov = H^-1 Omega H^-1,  H = J^T J,  g_i = J_i^T r_i (whitened, pose i),
//   Omega = sum_i g_i g_i^T + sum_{l=1..L} (1 - l/(L+1)) sum_i (g_i g_{i-l}^T + g_{i-l} g_i^T),
// L = covariance.hac_lag_s / (median camera period). Both are written to result.yaml (the chosen one in
// estimates, the other under covariance_other). covariance.method: block_jackknife instead deletes one block
// of covariance.block_jackknife_s of camera poses at a time and re-solves (same weights):
//   Cov = (n-1)/n sum_k (theta_k - mean)(theta_k - mean)^T  (theta_k: tangent-space difference to the solution);
// it also covers an error that depends on the trajectory (pose-dependent tracker or robot errors), which the
// two above treat as noise of the wrong correlation (ETH: the halves' T_tool_cam ty and tz differ by 6.4 and 4.3
// HAC sigma but by 2.2 and 1.8 jackknife sigma, see tests/pose_only/ethz_test.cc).
// Initialisation: clock offset by cross-correlating the angular speed norms of the two streams (init.h
// InitClockOffset, with the camera's angular velocity over init.speed_baseline in the place of the gyro; the
// speed norm is the same in every frame of a rigid body); T_tool_cam and T_base_target by
// cv::calibrateRobotWorldHandEye (init.h RobotWorldHandEye) on time-aligned pairs with distinct rotations.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <optional>
#include <string>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/models/spline.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

struct PoseOnlyConfig {
  std::string file;                        // where it was read from ("" = defaults)
  bool estimate_drift = false;             // clock.drift: estimate | fixed (at 0)
  std::optional<double> nominal_offset;    // s, DESIGN.md clock.offset; start value instead of the correlation
  std::optional<Pose> nominal_tool_cam;    // start value instead of the hand-eye initialisation (both needed)
  std::optional<Pose> nominal_base_target;
  double knot_spacing = 0.0;               // s; 0 = twice the median robot sample period
  RobustLoss loss{LossType::kNone, 3.0};   // on the whitened 6-vector of each camera pose
  bool per_axis_noise = true;              // noise.model: per_axis | isotropic
  bool estimate_noise = true;              // a-posteriori sigmas from the residuals
  double rotation_rad = 1e-3;              // rad: configured sigma (start value when estimated)
  double position_m = 1e-3;                // m
  bool hac_covariance = false;             // covariance.method: white | hac
  double hac_lag_s = 1.0;                  // s, Newey-West window
  bool jackknife_covariance = false;       // covariance.method: block_jackknife (overrides hac_covariance)
  double jackknife_block_s = 4.0;          // s, covariance.block_jackknife_s
  // Initialisation.
  double clock_window = 60.0;              // s, +- around clock_center
  double clock_center = 0.0;               // s
  double clock_rate = 100.0;               // Hz, grid of the cross-correlation
  double speed_baseline = 0.2;             // s, camera angular speed from poses this far apart (noise)
  int hand_eye_pairs = 60;
  double min_rotation_deg = 5.0;
  // Solver.
  int max_iterations = 100;
  int threads = 2;
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  bool quiet = false;
};

// True when the file's `format:` is rigcal-pose-only-1 (false for anything else or an unreadable file).
bool IsPoseOnlyConfig(const std::string& config_path);
// Strict reader (InputError with file, line and key; unknown keys rejected).
PoseOnlyConfig LoadPoseOnlyConfig(const std::string& path);

// Solves; result.yaml content with method pose_only. InputError when the dataset lacks robot or target
// poses, SolveError when the initialisation or the solve fails.
Result SolvePoseOnly(const Dataset& d, const PoseOnlyConfig& c);

// Interpolated T_base_tool at robot time t (s, the spline's time) for any scalar: the segment is chosen from
// the scalar part of t (clamped to the spline's range; outside it the end segment's polynomial is extended).
template <typename T>
void SplinePoseAt(const PoseSpline& sp, const T& t, Quat<T>* q, Vec3<T>* p);

// The residual above for one camera pose. Parameter blocks: q_tool_cam (4, x y z w), p_tool_cam (3),
// q_base_target (4), p_base_target (3), offset (1, s, relative to the solver's time references), drift (1).
struct PoseOnlyResidual {
  PoseOnlyResidual(const PoseSpline* spline, const Pose& T_cam_target_meas, double t_pc,
                   const Eigen::Matrix<double, 6, 1>& sigma, RobustLoss loss)
      : spline_(spline), meas_(T_cam_target_meas), t_pc_(t_pc), inv_sigma_(sigma.cwiseInverse()), loss_(loss) {}

  template <typename T>
  bool operator()(const T* q_tc, const T* p_tc, const T* q_bt, const T* p_bt, const T* offset, const T* drift,
                  T* r) const;

  static ceres::CostFunction* Create(const PoseSpline* spline, const Pose& T_cam_target_meas, double t_pc,
                                     const Eigen::Matrix<double, 6, 1>& sigma, RobustLoss loss) {
    return new ceres::AutoDiffCostFunction<PoseOnlyResidual, 6, 4, 3, 4, 3, 1, 1>(
        new PoseOnlyResidual(spline, T_cam_target_meas, t_pc, sigma, loss));
  }

  const PoseSpline* spline_;
  Pose meas_;
  double t_pc_;
  Eigen::Matrix<double, 6, 1> inv_sigma_;
  RobustLoss loss_;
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
bool PoseOnlyResidual::operator()(const T* q_tc, const T* p_tc, const T* q_bt, const T* p_bt, const T* offset,
                                  const T* drift, T* r) const {
  const T t_robot = T(t_pc_) + offset[0] + drift[0] * T(t_pc_);
  Quat<T> q_b_tool;
  Vec3<T> p_b_tool;
  SplinePoseAt(*spline_, t_robot, &q_b_tool, &p_b_tool);
  const Quat<T> Q_tc = QuatFromArray(q_tc), Q_bt = QuatFromArray(q_bt);
  const Eigen::Map<const Vec3<T>> P_tc(p_tc), P_bt(p_bt);
  // T_base_cam = T_base_tool * T_tool_cam; T_cam_target = T_base_cam^-1 * T_base_target.
  const Quat<T> q_b_cam = q_b_tool * Q_tc;
  const Vec3<T> p_b_cam = q_b_tool * P_tc + p_b_tool;
  const Quat<T> q_cam_b = q_b_cam.conjugate();
  const Quat<T> q_pred = q_cam_b * Q_bt;
  const Vec3<T> p_pred = q_cam_b * (P_bt - p_b_cam);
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
