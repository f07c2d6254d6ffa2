// The pose-pair problem at robot stations (configs/pose_pairs.yaml, format rigcal-pose-pairs-1): hand-eye and
// robot-world from pairs of a robot pose and the camera's pose of the target at the same station, the data
// MoveIt Calibration and easy_handeye record (`rigcal import moveit`). No corners, no IMU, no clock: pair i is
// the robot pose and the camera-from-target pose with the same stamp.
//
// Rig, from the dataset (`rig:` in problem.yaml):
//   eye_in_hand: the camera on the tool; estimates T_tool_cam and T_base_target;
//   eye_to_hand: the camera fixed in the cell, the target on the tool; estimates T_base_cam and T_tool_target.
// Residual: residuals/station_pose_residual.h (camera frame, 3 rotation + 3 position components).
// Noise: per component (noise.model: per_axis) or one rotation and one position figure (isotropic), estimated
// from the residuals by default and iterated to their fixed point (re-weight, re-solve):
//   sigma_k^2 = sum_i r_ik^2 / (N - n / 6)     (per_axis; isotropic pools three axes: / (3 N - n / 2))
// with N pairs and n = 12 free parameters; the robot poses are taken as exact (their error is part of what the
// estimated noise absorbs). Covariance: the problem layer's information (problem/information.h, no nuisance
// blocks) of the whitened residuals, (J^T J)^-1 in the tangent space (rotation sigma = that of phi in
// R = Exp(phi) R_hat).
// Initialisation: Park and Martin's AX = XB (cv::calibrateHandEye, CALIB_HAND_EYE_PARK) on all pairs, the robot
// poses inverted for eye-to-hand as OpenCV's documentation prescribes; Z as the mean of C_i X B_i (chordal mean
// of the rotations).
#pragma once

#include <string>

#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

struct PosePairsConfig {
  std::string file;                       // where it was read from ("" = defaults)
  RobustLoss loss{LossType::kNone, 3.0};  // on the whitened 6-vector of each pair
  bool per_axis_noise = true;             // noise.model: per_axis | isotropic
  bool estimate_noise = true;             // a-posteriori sigmas from the residuals
  double rotation_rad = 1e-3;             // rad: configured sigma (start value when estimated)
  double position_m = 1e-3;               // m
  int max_variance_iterations = 50;
  double unobservable_ratio = 1e-9;  // covariance.unobservable_ratio (scaled eigenvalue)
  int max_iterations = 100;
  int threads = 2;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  bool quiet = false;
};

// True when the file's `format:` is rigcal-pose-pairs-1 (false for anything else or an unreadable file).
bool IsPosePairsConfig(const std::string& config_path);
// Strict reader (InputError with file, line and key; unknown keys rejected).
PosePairsConfig LoadPosePairsConfig(const std::string& path);

// Solves; result.yaml content with method pose_pairs. InputError when the dataset has no robot stations with
// camera-from-target poses of the same stamps (at least 3 pairs), SolveError when the solve fails.
Result SolvePosePairs(const Dataset& d, const PosePairsConfig& c);

}  // namespace rigcal
