// Initialisation of the joint problem without hand-made guesses (DESIGN.md):
//  1. intrinsics by Zhang's method (cv::calibrateCamera) on a spread subset of images,
//  2. the clock offset by cross-correlating the angular-speed norm of the gyro
//     with that of the robot poses over +-window, refined below one sample,
//  3. T_tool_cam and T_base_target by cv::calibrateRobotWorldHandEye (Shah) on
//     time-aligned image/robot pairs, frames with too little rotation between them dropped,
//  4. R_cam_imu by a rotation fit (Kabsch) of gyro rates to the robot's body rates, gyro bias from the mean,
//  5. the spline by a least-squares fit to the robot poses.
#pragma once

#include <string>
#include <vector>

#include "rigcal/io/dataset.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {

struct ClockInit {
  double offset = 0.0;     // solver offset (CalibState::clock[0])
  double peak = 0.0;       // correlation at the peak
  double second = 0.0;     // best correlation more than 2 s away from the peak
  std::vector<double> lags;  // DESIGN.md clock.offset values tried, s
  std::vector<double> corr;  // normalised correlation at each
};

struct InitReport {
  ClockInit clock;
  int images_zhang = 0;
  double zhang_rms_px = 0.0;
  int hand_eye_frames = 0;
  int cam_imu_samples = 0;
  double spline_fit_rms_m = 0.0;
  double spline_fit_rms_rad = 0.0;
};

void InitIntrinsics(const Dataset& d, const JointConfig& c, CalibState* s, InitReport* report);
ClockInit InitClockOffset(const Dataset& d, const JointConfig& c, const CalibState& s);
// The same from the specific force |a - g| (accelerometer norm against the robot's second differences):
// for motion without rotation. Throws SolveError when nothing correlates.
ClockInit InitClockOffsetFromAccel(const Dataset& d, const JointConfig& c, const CalibState& s);
void InitHandEye(const Dataset& d, const JointConfig& c, CalibState* s, InitReport* report);
void InitCamImuRotation(const Dataset& d, CalibState* s, InitReport* report);
// Knots at spacing c.knot_spacing over the robot recording, fitted to the poses.
void FitSplineToRobot(const Dataset& d, const JointConfig& c, const NoiseSpec& noise, CalibState* s,
                      InitReport* report);

// For choosing hand-eye pairs: true when the tool orientation q differs from every kept one by more than
// min_rotation_rad and by less than 175 deg (pairs near 0 or 180 deg are degenerate for AX = ZB).
bool DistinctToolRotation(const std::vector<Pose>& kept, const Eigen::Quaterniond& q, double min_rotation_rad);

// cv::calibrateRobotWorldHandEye (Shah) on pairs (T_base_tool_i, T_cam_target_i): world = target,
// gripper = tool, so OpenCV's base2world is T_target_base and gripper2cam is T_cam_tool. Throws
// SolveError when OpenCV fails.
void RobotWorldHandEye(const std::vector<Pose>& T_base_tool, const std::vector<Pose>& T_cam_target,
                       Pose* T_base_target, Pose* T_tool_cam);

// Camera-IMU rigs without a robot (rig: camera_imu): a copy of the dataset whose "robot" stream is the camera's
// pose in the target frame from every image (T_base_tool := T_target_cam = T_cam_target^-1 by solvePnP with the
// state's intrinsics, stamped with the image's PC stamp), so that the robot-driven initialisation steps serve;
// the spline then spans these poses. Images outside the IMU's span, whose pose fails, or that reproject worse
// than 3 px RMS are left out; report->hand_eye_frames counts the poses kept. Robot noise figures: 1 mm and
// 1 mrad (fit weights only).
Dataset CameraPoseDataset(const Dataset& d, const CalibState& s, InitReport* report);

// Gravity in the spline's base frame (the target, rig camera_imu) from the mean specific force:
// f = R_base_imu^T (a - g), and over a recording of bounded velocity mean(a) ~ 0, so
// g ~ -mean(R_base_imu(t) f(t)), R_base_imu = R_spline(t) R_tool_cam R_cam_imu. Sets s->gravity_tilt.
void InitGravity(const Dataset& d, CalibState* s);

// A camera pose from one image's corners with the state's intrinsics (solvePnP); false when it fails.
bool ImagePose(const Dataset& d, const ImageObs& img, const CalibState& s, Pose* T_cam_target);

}  // namespace rigcal
