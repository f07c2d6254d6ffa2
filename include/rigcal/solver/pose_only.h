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
// Residual of camera pose i (residuals/pose_pair_residual.h), a 6-vector in the camera frame whitened per
// component by sigma_k:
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

#include <Eigen/Core>
#include <optional>
#include <string>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/residuals/pose_pair_residual.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

// covariance.method: white ((J^T J)^-1 of the whitened residuals), hac (Newey-West sandwich) or block_jackknife.
enum class PoseCovariance { kWhite, kHac, kBlockJackknife };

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
  PoseCovariance covariance = PoseCovariance::kWhite;  // covariance.method
  double hac_lag_s = 1.0;                  // s, Newey-West window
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

}  // namespace rigcal
