// The joint calibration: one Ceres problem over robot pose, target corner,
// gyro and accelerometer residuals (DESIGN.md), the trajectory a continuous-
// time spline, with robust losses and the covariance of every calibration
// scalar with the trajectory marginalised (Schur complement, CHOLMOD).
#pragma once

#include <string>
#include <vector>

#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/init.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {

// The bias walks' knots with their sigmas (Result::files), beside result.yaml when a bias walks.
constexpr const char* kImuBiasFile = "imu_bias.csv";

struct JointOutput {
  Result result;
  CalibState state;
  InitReport init;
};

// Initialises (init.h), solves and computes the covariance. Throws SolveError
// on a failure to converge, InputError on an unusable configuration.
JointOutput SolveJoint(const Dataset& dataset, const JointConfig& config);

// Residual statistics per sensor ("camera" px, "gyro" rad/s, "accel" m/s^2,
// "robot_position" m, "robot_rotation" rad) of a state on a dataset, without
// robust losses. Measurements outside the spline's time span are skipped.
std::map<std::string, SensorResiduals> EvaluateResiduals(const Dataset& dataset, const CalibState& state,
                                                         const JointConfig& config);

// Per-measurement residuals beside result.yaml, for plots (rigcal report):
// residuals_camera.csv (stamp_ns, corner_id, u, v, du, dv [px]; du = predicted - measured),
// residuals_imu.csv (stamp_ns, measured and predicted gyro [rad/s] and accel [m/s^2]),
// residuals_robot.csv (stamp_ns, spline - measured position [m] and rotation vector Log(R_meas^T R) [rad]),
// clock_correlation.csv (offset_s, correlation of the clock initialisation).
void WriteResidualFiles(const Dataset& dataset, const JointOutput& output, const std::string& dir);

// The trajectory alone re-fitted to the robot poses (the calibration blocks held).
void RefitTrajectory(const Dataset& dataset, const JointConfig& config, CalibState* state);

}  // namespace rigcal
