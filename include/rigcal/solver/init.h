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

#include <Eigen/Core>

#include "rigcal/io/dataset.h"
#include "rigcal/models/camera.h"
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

// One view of the target: its points (target frame, m) and where the camera saw them (px).
struct TargetView {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> uv;
};
// The view of one image of the dataset (its corners' ids looked up in the target).
TargetView ImageView(const Dataset& d, const ImageObs& img);

// Zhang's method (cv::calibrateCamera, or cv::fisheye::calibrate for the equidistant model), shared by the
// joint's and the static problems' initialisation. The callers differ in what they hand it, and keep doing so:
//  - which images: those with >= max(6, floor(min_corner_fraction * most)) corners, `most` the largest count of
//    any image, spread evenly up to max_images (ZhangImages). The joint uses 3/4 (it wants most of the board in
//    every view), the static problems 1/2 (Bouguet's and OpenCV's sample sets have partial views);
//  - which distortion entries OpenCV holds at 0 (`fixed`: k1 k2 k3 k4 each by its CALIB_FIX_K* flag, p1 with p2
//    by CALIB_ZERO_TANGENT_DIST). The static problems pass their fixed_intrinsics; the joint only k3 of the
//    pinhole model (the other entries it holds are held at Zhang's value by the solve).
struct ZhangOptions {
  double min_corner_fraction = 0.75;
  int max_images = 40;
  std::vector<std::string> fixed;
};
// Zhang's method starts from a homography per view, so it takes only a target whose points all lie in its own
// z = 0 plane (OpenCV refuses any other: "For non-planar calibration rigs the initial intrinsic matrix must be
// specified"). InputError naming `file` and the key nominal.camera.intrinsics (the start to give instead) and the
// first point more than 1 um off that plane, when this target is not so.
void RequireZhangTarget(const std::vector<Eigen::Vector3d>& target_points, const std::string& file);
// Indices (into corner_counts) of the images Zhang's method uses.
std::vector<int> ZhangImages(const std::vector<size_t>& corner_counts, const ZhangOptions& o);
// Intrinsics (models/camera.h layout, 9) from the views; returns OpenCV's RMS reprojection error (px).
// max_iterations: of OpenCV's own refinement (0: OpenCV's default, 30 for calibrateCamera, 100 for fisheye); a
// caller that refines the result itself can stop it early. SolveError when OpenCV throws.
double ZhangIntrinsics(LensModel lens, const std::vector<const TargetView*>& views, int width, int height,
                       const std::vector<std::string>& fixed, double* intrinsics, int max_iterations = 0);

// T_cam_target of one view by cv::solvePnP (iterative) with the given intrinsics (equidistant: the pixels are
// undistorted first); false when it fails, with fewer than 4 points, or with the target behind the camera.
bool PoseFromView(LensModel lens, const double* intrinsics, const TargetView& v, Pose* T_cam_target);

void InitIntrinsics(const Dataset& d, const JointConfig& c, CalibState* s, InitReport* report);
// Cameras 1, 2, ... of a dataset with several cameras (problem.yaml more_cameras:), after camera 0's intrinsics:
// s->cams sized and started. Each camera's intrinsics: its dataset nominal ones (problem.yaml more_cameras[k-1].
// nominal_intrinsics, unless dataset_intrinsics: ignore), else Zhang's method on its images as camera 0's;
// T_cam0_camk from the images both cameras took at one stamp: T_cam0_target T_camk_target^-1 by solvePnP on each,
// averaged (MeanPose), the pairs more than max(5 mm, 3 x the median) from the first mean dropped and averaged again;
// the latency at camera 0's. InputError naming more_cameras when a camera shares no stamp with camera 0.
void InitExtraCameras(const Dataset& d, const JointConfig& c, CalibState* s, bool quiet);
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
// 1 mrad (fit weights only). The images' poses are found on `threads` threads.
Dataset CameraPoseDataset(const Dataset& d, const CalibState& s, InitReport* report, int threads = 1);

// Gravity in the spline's base frame (the target, rig camera_imu) from the mean specific force:
// f = R_base_imu^T (a - g), and over a recording of bounded velocity mean(a) ~ 0, so
// g ~ -mean(R_base_imu(t) f(t)), R_base_imu = R_spline(t) R_tool_cam R_cam_imu. Sets s->gravity_tilt.
void InitGravity(const Dataset& d, CalibState* s);

// A camera pose from one image's corners with the state's intrinsics (solvePnP); false when it fails.
bool ImagePose(const Dataset& d, const ImageObs& img, const CalibState& s, Pose* T_cam_target);

}  // namespace rigcal
