// The stepwise calibration protocol of the seed (seed/calibration_protocol.md,
// section 3.6), one function per step, each with its options struct.
//
// Order in which RunStepwise (stepwise.h) calls them: 1 target from the marks, 2 Zhang,
// 6 clock offset (needed to find the robot pose of an image and the IMU samples of a
// protocol segment), 3 camera in the tool frame, 4 IMU axes, 5 lever arm.
//
// Times: double seconds of the streams' own int64 stamps (stamp_ns * 1e-9); the robot's
// protocol segments are seconds from its first pose: t_robot = robot[0].stamp + segment.start.
// Clock model (DESIGN.md): t_robot = t_pc + clock.offset.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"

namespace rigcal {
namespace stepwise {

// ---------------------------------------------------------------- step 1: target from two marks
struct TargetFromMarksOptions {
  // false (the protocol): the target lies in the base's z = 0 plane, tz = 0.
  // true: tz = mean z of the two measured marks.
  bool z_from_marks = false;
};

struct TargetFromMarksResult {
  Pose T_base_target;           // rotation about base z only (level target)
  double yaw = 0.0;             // rad
  Eigen::Matrix3d cov_xy_yaw;   // first-order covariance of (tx [m], ty [m], yaw [rad])
  double distance_in_target = 0.0;  // m, |B - A| on the sheet
  double distance_in_base = 0.0;    // m, |B - A| measured (xy)
};

// From marks A, B (point_in_target p_A, p_B; measured tool-tip positions m_A, m_B in base):
//   yaw = atan2(d_m.y, d_m.x) - atan2(d_p.y, d_p.x),   d = B - A (xy components),
//   t_xy = mean(m)_xy - Rz(yaw) mean(p)_xy          (least squares over both marks),
//   tz = 0 (or mean(m).z), rx = ry = 0.
// Covariance: J diag(sigma^2) J^T with J = d(tx, ty, yaw) / d(m_A.xy, m_B.xy) (central
// differences), sigma = marks_sigma per axis. Needs exactly two marks (InputError otherwise).
TargetFromMarksResult TargetFromMarks(const std::vector<CalibrationMark>& marks, double marks_sigma,
                                      const TargetFromMarksOptions& options, const std::string& file = "");

// ---------------------------------------------------------------- step 2: Zhang's method
struct ZhangOptions {
  int max_images = 40;       // images given to calibrateCamera, spread evenly over time (0: all)
  int min_corners = 12;      // an image is used (here and in step 3) only with this many corners
  bool estimate_k3 = false;  // false: k3 fixed at 0 (Bouguet's toolbox default)
  int max_iterations = 100;  // Levenberg-Marquardt of calibrateCamera
  double epsilon = 1e-12;    // its stopping threshold
};

struct ZhangResult {
  double intrinsics[9] = {0};            // fx, fy, cx, cy, k1, k2, p1, p2, k3 (px, px, px, px, 1...)
  std::optional<double> sigma[9];        // stdDeviationsIntrinsics; none for fixed entries
  double rms_px = 0.0;                   // calibrateCamera's RMS reprojection error per corner (sqrt(sum e^2 / N))
  std::vector<size_t> images_used;       // indices into Dataset::images
  int images_eligible = 0;               // images with >= min_corners
};

// cv::calibrateCamera (the overload with stdDeviationsIntrinsics; calibrateCameraExtended in
// OpenCV 3), pinhole + k1 k2 p1 p2 (+k3), no skew. InputError if the camera
// model is not pinhole-radtan or fewer than 3 eligible images exist.
ZhangResult CalibrateZhang(const Dataset& dataset, const ZhangOptions& options);

struct ImagePose {
  size_t image = 0;     // index into Dataset::images
  double t_pc = 0.0;    // s, PC clock (image stamp)
  Pose T_cam_target;
  double rms_px = 0.0;  // reprojection RMS of this image with the pose, per coordinate (sqrt(sum e^2 / 2N))
};

// solvePnP (iterative, planar initialisation by OpenCV) with fixed intrinsics for every image
// with >= min_corners corners.
std::vector<ImagePose> EstimateImagePoses(const Dataset& dataset, const double intrinsics[9], int min_corners);

// ---------------------------------------------------------------- step 6: clock offset
struct ClockOptions {
  int filter_order = 4;         // Butterworth order
  double cutoff_hz = 1.0;       // Hz
  // "projection": accelerometer projected on the direction of base x in the IMU frame
  // (d = R_tool_imu^T R_base_tool(0)^T e_x, nominal R_tool_imu); "nearest_axis": the IMU axis
  // most aligned with d, with its sign.
  std::string axis_mode = "projection";
  std::string threshold_mode = "relative";  // "relative": fraction * A (2 pi f)^2; "absolute"
  double threshold_fraction = 0.2;          // of the expected peak acceleration
  double threshold_absolute = 0.1;          // m/s^2
  double baseline_s = 0.5;                  // s of IMU data at its start that define the still level
  double min_quiet_s = 1.0;                 // s below threshold that end the sine (the pause is 2 s)
  double min_lobe_s = 0.25;                 // s; shorter excursions above the threshold are ignored
};

struct BurstDetection {
  bool found = false;
  double start = 0.0, end = 0.0;  // s, first crossing and last crossing before the quiet spell
  double baseline = 0.0;          // still level (mean over the baseline window)
  double noise_std = 0.0;         // std of the signal over the baseline window (EstimateClockOffset: of the filtered noise)
  double slope_start = 0.0, slope_end = 0.0;  // d|s - baseline|/dt at the crossings
};

// Finds where |s(t) - baseline| first exceeds `threshold` after the baseline window
// [t0, t0 + baseline_s] (which must stay below it) and where it last exceeds it before staying
// below for min_quiet_s; crossing instants linearly interpolated between samples. Excursions above
// the threshold shorter than min_lobe_s are ignored (the zero-phase filter's ringing ahead of and
// after a fast onset, spikes).
BurstDetection DetectBurst(const std::vector<double>& t, const std::vector<double>& s, double threshold,
                           double baseline_s, double min_quiet_s, double min_lobe_s = 0.0);

struct ClockResult {
  double offset = 0.0;       // s, t_robot - t_pc
  // s, noise-only first order: 1/2 sqrt(s_start^2 + s_end^2), s = sigma_f / slope at the crossing, with
  // sigma_f = (raw std over the baseline window) * sqrt(sum h^2) (h: filtfilt impulse response).
  double sigma = 0.0;
  double offset_start = 0.0, offset_end = 0.0;  // s, from the start and from the end alone
  double robot_start = 0.0, robot_end = 0.0;    // s, robot clock (segment start, end)
  BurstDetection detection;  // PC clock, s
  double threshold = 0.0;    // m/s^2 above the still level
  double expected_peak = 0.0;  // m/s^2, A (2 pi f)^2
  double sample_rate = 0.0;  // Hz (median IMU rate)
  Eigen::Vector3d axis_in_imu = Eigen::Vector3d::UnitX();
};

// offset = mean(robot_start - pc_start, robot_end - pc_end). InputError when the dataset has no
// time_sync segment or no IMU; SolveError when the sine is not found.
ClockResult EstimateClockOffset(const Dataset& dataset, const Eigen::Matrix3d& R_tool_imu_nominal,
                                const ClockOptions& options);

// ---------------------------------------------------------------- step 3: camera in the tool frame
struct HandEyeOptions {
  // "seed_average": T_tool_cam_i = T_base_tool(t_i)^-1 T_base_target T_cam_target_i^-1, averaged;
  // "calibrate_hand_eye": cv::calibrateHandEye (Park) on time-aligned pairs.
  std::string method = "seed_average";
  int max_images = 0;           // images used (0: all poses of step 2's solvePnP), spread evenly
  int max_hand_eye_images = 60;  // stations given to calibrateHandEye (all pairs: n (n-1) / 2 motions)
  double max_robot_gap_s = 0.1;  // an image is skipped when its bracketing robot poses are further apart
};

struct HandEyeResult {
  Pose T_tool_cam;
  // seed_average: sample covariance of the per-image estimates / n (rotation: of phi_i =
  // Log(R_i R_mean^T)); assumes independent images, so it is optimistic for a continuous path.
  std::optional<Eigen::Matrix3d> cov_t, cov_r;
  int images_used = 0;
  double spread_t = 0.0;  // m, RMS distance of the per-image translations from the mean
  double spread_r = 0.0;  // rad, RMS angle of the per-image rotations from the mean
};

// Robot pose at robot time t (s): slerp / linear between the bracketing samples; nullopt outside
// the record or across a gap larger than max_gap_s.
std::optional<Pose> InterpolateRobot(const std::vector<RobotPose>& robot, double t_robot, double max_gap_s);

// Chordal L2 mean of rotations: the unit eigenvector of sum q_i q_i^T with the largest
// eigenvalue (Markley et al. 2007), which minimises sum ||R - R_i||_F^2.
Eigen::Quaterniond AverageRotations(const std::vector<Eigen::Quaterniond>& q);

HandEyeResult EstimateToolCam(const std::vector<RobotPose>& robot, const std::vector<ImagePose>& poses,
                              const Pose& T_base_target, double clock_offset, const HandEyeOptions& options);

// ---------------------------------------------------------------- several cameras: camera k in camera 0
// The protocol has one camera. A stereo head is calibrated as a checkerboard toolbox's stereo step does it, in the
// manner of step 3: each camera's intrinsics by step 2 on its own images, then per image both cameras took (one
// stamp) T_cam0_camk,i = T_cam0_target,i T_camk_target,i^-1 from each camera's solvePnP pose, averaged, with
// step 3's sigma (sample covariance / n, images assumed independent).
// The mean of per-image estimates of one rigid pose (rotations by AverageRotations) and the protocol's sigma: the
// sample covariance / n of the translations and of the rotation errors Log(R_i R_mean^T) (images taken as
// independent); step 3's seed_average and the stereo step below.
struct PoseSampleMean {
  Pose T;
  Eigen::Matrix3d cov_t = Eigen::Matrix3d::Zero(), cov_r = Eigen::Matrix3d::Zero();
  double spread_t = 0.0, spread_r = 0.0;  // m, rad: RMS of the per-image estimates about the mean
};
PoseSampleMean MeanOfPoseSamples(const std::vector<Eigen::Quaterniond>& q, const std::vector<Eigen::Vector3d>& t);

struct CameraInCamera0Result {
  PoseSampleMean T_cam0_cam;  // its mean T, covariances and spreads
  int images_used = 0;
};
// poses0 / posesk: step 2's poses of camera 0 and k, their `image` indices into images0 / imagesk (paired by
// stamp). SolveError with fewer than 2 shared images.
CameraInCamera0Result EstimateCameraInCamera0(const std::vector<ImagePose>& poses0,
                                              const std::vector<ImageObs>& images0,
                                              const std::vector<ImagePose>& posesk,
                                              const std::vector<ImageObs>& imagesk);

// ---------------------------------------------------------------- step 4: IMU axes
struct ImuAxesOptions {
  // "seed_rule" (the seed: "within 1 % ... consequently, no correction"): R_tool_imu = nominal;
  //   the angles are reported against `tolerance` (a warning when one exceeds it), never applied;
  // "apply": always the fitted (Kabsch) rotation;
  // "apply_beyond_tolerance": the fitted rotation only when some axis exceeds `tolerance`.
  std::string rule = "seed_rule";
  double tolerance = 0.01;  // |sin(angle)|, "within 1 %"
  Eigen::Matrix3d R_tool_imu_nominal = Eigen::Matrix3d::Identity();  // IMU housing axes = tool axes
  double trim_s = 1.0;      // s cut at both ends of each segment
};

struct AxisFit {
  std::string axis;                    // x y z roll pitch yaw
  std::string sensor;                  // accel or gyro
  Eigen::Vector3d measured_in_imu;     // principal direction, sign along expected
  Eigen::Vector3d expected_in_imu;     // R_tool_imu_nominal^T e_axis
  double angle = 0.0;                  // rad
  double sin_angle = 0.0;
  double linearity = 0.0;              // largest eigenvalue / sum of eigenvalues
  int samples = 0;
};

struct ImuAxesResult {
  std::vector<AxisFit> axes;
  Eigen::Matrix3d R_tool_imu_fit = Eigen::Matrix3d::Identity();  // Kabsch over the axes found
  Eigen::Matrix3d R_tool_imu = Eigen::Matrix3d::Identity();      // the one used
  bool within_tolerance = true;
  bool corrected = false;
};

// Principal direction (unit eigenvector of the largest eigenvalue of the covariance of the
// mean-removed vectors); *linearity = lambda_max / trace.
Eigen::Vector3d PrincipalDirection(const std::vector<Eigen::Vector3d>& v, double* linearity = nullptr);

// Kabsch: the rotation R minimising sum |to_i - R from_i|^2.
Eigen::Matrix3d FitRotation(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to);

// Regression per `axis` segment of Dataset::protocol (IMU samples with t_pc + offset inside the
// trimmed segment), accelerometer for x y z, gyro for roll pitch yaw (about tool x y z).
ImuAxesResult EstimateImuAxes(const Dataset& dataset, double clock_offset, const ImuAxesOptions& options);

// ---------------------------------------------------------------- step 5: lever arm
struct LeverArmOptions {
  std::string mode = "co_located";  // the seed's assumption p_cam_imu = 0; or "measured"
  Eigen::Vector3d p_cam_imu = Eigen::Vector3d::Zero();  // m, used when measured
  std::optional<double> sigma;      // m per axis of a measured value (none: not stated)
};

struct LeverArmResult {
  Eigen::Vector3d p_cam_imu = Eigen::Vector3d::Zero();
  std::optional<double> sigma;
};

LeverArmResult LeverArm(const LeverArmOptions& options);

}  // namespace stepwise
}  // namespace rigcal
