// Partial calibration problems on static target poses (no trajectory spline, no IMU):
//
//  camera_only (configs/camera_only.yaml, format rigcal-camera-only-1):
//    unknowns: the intrinsics (models/camera.h layout, entries of fixed_intrinsics held) and one target pose
//    per image, T_cam_target_i (rotation on the LeftQuaternionManifold, translation in m).
//    u_ij = Project(intrinsics, R_cam_target_i X_j + p_cam_target_i).
//  hand_eye (configs/hand_eye.yaml, format rigcal-hand-eye-1):
//    the dataset's robot poses are stations (robot.discrete: true); image i is paired with the robot pose of
//    the same stamp (the importers write the station index on both clocks). Unknowns: T_tool_cam,
//    T_base_target and optionally the intrinsics; the robot poses are taken as exact (robot_poses: exact) or
//    are measurements of a per-station pose variable (robot_poses: estimated, noise from robot_noise: or
//    estimated as variance components):
//    T_cam_target_i = (T_base_tool_i T_tool_cam)^-1 T_base_target.
//    Eye-to-hand rigs (problem.yaml rig: eye_to_hand): T_base_cam and T_tool_target,
//    T_cam_target_i = T_base_cam^-1 T_base_tool_i T_tool_target.
//
// Residual of each corner: (u_pred - u_meas) / sigma_px, robust loss per corner (default none).
// Initialisation: Zhang's method (cv::calibrateCamera / cv::fisheye::calibrate) for the intrinsics unless a
// nominal value is given, solvePnP per image, cv::calibrateRobotWorldHandEye (Shah) for the hand-eye problem.
//
// Pixel noise: the configured corner_px, or (noise.estimate_from_residuals: true) the a-posteriori
//   sigma_px = sqrt(sum |u_pred - u_meas|^2 / (2 N - n)),
// N corners, n free parameters (intrinsics + 6 per image pose, or the hand-eye blocks). The problem is built on the
// problem layer (include/rigcal/problem/): covariance of the calibration blocks = S^-1 of the whitened residuals
// with the per-image (or per-station) poses eliminated block-diagonally (6x6 blocks):
//   S = H_gg - sum_i H_gi H_ii^-1 H_ig,   Cov = S^-1   (tangent space; rotation sigma = that of phi in
//   R = Exp(phi) R_hat, DESIGN.md).
// Where S is singular (a direction below 1e-12 of the largest eigenvalue, unit diagonal) the parameters of that
// direction are reported `unobservable` (no sigma; result.yaml observability:) and the others are estimated with
// them held at their values, as the joint problem does. Residuals under the layer's keys (camera; robot_rotation and
// robot_position for robot_poses: estimated); variance_factor = chi2 / (rows - parameters) at the weights solved.
// camera_only also reports the projection uncertainty (projection_uncertainty.h) over a grid, propagated as
// mrcal 2.2 does through the intrinsics AND every board pose (the point mapped through the mean of the board-pose
// perturbations), with the intrinsics-only figure beside it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"
#include "rigcal/models/camera.h"
#include "rigcal/io/result.h"
#include "rigcal/problem/outliers.h"
#include "rigcal/problem/time_correlation.h"
#include "rigcal/residuals/robust.h"
#include "rigcal/solver/projection_uncertainty.h"

namespace rigcal {

enum class StaticKind { kCameraOnly, kHandEye };

struct StaticConfig {
  std::string file;  // where it was read from ("" = defaults)
  StaticKind kind = StaticKind::kCameraOnly;
  bool estimate_intrinsics = true;                // hand_eye: intrinsics: estimate | fixed
  // hand_eye `intrinsics: dataset`: held at the dataset's camera.nominal_intrinsics (problems/README.md) when the
  // dataset carries them (a published calibration, e.g. ViSP's), estimated when it does not; the choice is said
  // and recorded in result.yaml (solver.intrinsics_source).
  bool intrinsics_from_dataset = false;
  std::string intrinsics_source;  // set by the solve: where the intrinsics came from (result.yaml solver:)
  std::optional<Eigen::VectorXd> nominal_intrinsics;  // 9 (models/camera.h layout); start (or fixed) value
  std::vector<std::string> fixed_intrinsics;      // held at their start value (e.g. k3, held at 0 by Zhang)
  // fixed_intrinsics: auto (the reader's default, and this struct's): besides fixed_intrinsics, k3 (equidistant:
  // k4) is held at 0 or freed as the data say: the model with it free (after its outlier rounds) against the one
  // with it held, on the same corners, by BIC; choice and evidence in result.yaml lens_selection:. Only when the
  // intrinsics are estimated. A configuration that lists fixed_intrinsics sets this false.
  bool select_lens = true;
  // Corner outliers (problem/outliers.h): rejected beyond threshold_sigmas robust sigmas, solved again until none
  // is new; result.yaml outliers: lists them. Key outliers: {reject, threshold_sigmas, max_rounds}.
  OutlierOptions outliers;
  RobustLoss loss{LossType::kNone, 3.0};          // per corner, scale in sigmas
  std::optional<double> corner_px;                // px; default: the dataset's noise.corner_px
  bool estimate_noise = true;                     // a-posteriori sigma from the residuals
  int init_max_images = 60;                       // images for Zhang's method (spread over the set)
  int max_iterations = 200;
  int threads = 2;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  bool quiet = false;
  // hand_eye: robot_poses: exact (default; T_base_tool_i constants) | estimated (a 6-dof variable per station with
  // the measurement residual r = [Log(R_meas^T R_i) / rotation_rad; (p_i - p_meas) / position_m]). Noise from
  // robot_noise: {rotation_rad, position_m} or the dataset's noise.robot_*; with estimate_from_residuals (default
  // true) the pixel and the two robot noise figures are variance components iterated to their fixed point
  // (sigma_k <- sigma_k sqrt(ss_k / redundancy_k)).
  bool robot_poses_estimated = false;
  // Set by the solve from the dataset's `rig:` (problem.yaml): eye_to_hand estimates T_base_cam (the camera fixed
  // in the base) and T_tool_target (the target on the tool), T_cam_target_i = T_base_cam^-1 T_base_tool_i
  // T_tool_target, in place of T_tool_cam and T_base_target.
  HandEyeRig rig;
  std::optional<double> robot_rotation_rad;  // rad
  std::optional<double> robot_position_m;    // m
  bool estimate_robot_noise = true;
  int max_variance_iterations = 100;
  // camera_only: projection uncertainty over a grid (projection_uncertainty.h), key projection_uncertainty:
  // {enabled: true, range: infinity | m, grid: [16, 12]}; unset = not computed.
  std::optional<ProjectionUncertaintyOptions> projection_uncertainty = ProjectionUncertaintyOptions{};
  // covariance: {time_correlation: true, correlation_block: 1.0 (s)}: the sigmas widened where the corner errors are
  // correlated between images beyond chance (a sandwich over blocks of the images' stamps,
  // problem/time_correlation.h); result.yaml time_correlation: says what moved.
  TimeCorrelationOptions time_correlation;
  // camera_only and hand_eye: target_warp: auto | estimate | none. estimate: the planar target's two warp entries (m, mrcal's
  // calobject_warp; BoardWarp in residuals/station_residual.h) are calibration unknowns, target.warp_x and
  // target.warp_y in result.yaml; none (the reader's default without the key): the target is flat; auto: the
  // warped model against the flat one on the same corners by BIC, the choice and both criteria in result.yaml
  // warp_selection: (with several cameras: in stage 3, the joint solve).
  bool estimate_warp = false;
  bool select_warp = false;  // auto (with estimate_warp)
  // camera_only with several cameras: target_points: auto | estimate | none. estimate: each point of a planar target
  // seen at least min_point_corners times gets an offset in the target's plane (m), estimated with everything else,
  // the refined target's position, orientation and mean scale held at the nominal one's (RefinedPointsGauge in
  // residuals/station_residual.h); the refined points in target_points_refined.csv, their summary in result.yaml
  // target_refinement:. none (the reader's default without the key): the points as given. auto: the refined model
  // against the nominal one on the same corners by BIC (in stage 3, after the warp's choice).
  bool estimate_points = false;
  bool select_points = false;  // auto (with estimate_points)
};

// True when `config_path` is a static-problem configuration (its `format:` is rigcal-camera-only-1 or
// rigcal-hand-eye-1). False for anything else, including files that cannot be read (the joint loader then
// reports the problem).
bool IsStaticProblemConfig(const std::string& config_path);

// Strict reader (InputError with file, line and key; unknown keys rejected).
StaticConfig LoadStaticConfig(const std::string& path);

// What a camera_only solve of one camera hands to the solve of several cameras (camera_rig.h): the lens, the
// intrinsics and which entries were held (by the configuration or the lens selection), the pixel noise used, and
// for every image used its stamp, board pose T_cam_target and corners with the outlier rounds' verdict; a
// hand_eye solve also its X and Z (HandEyeRig's names), the robot noise it used and each image's station.
struct CameraOnlyImage {
  int64_t stamp_ns = 0;
  Pose T_cam_target;
  Pose T_base_tool;                     // hand_eye: the robot's measured station pose at the stamp
  std::vector<int> ids;
  std::vector<Eigen::Vector3d> points;  // target frame, m
  std::vector<Eigen::Vector2d> uv;      // px
  std::vector<bool> outlier;            // rejected by the outlier rounds
};
struct CameraOnlySolution {
  LensModel lens = LensModel::kPinholeRadTan;
  double intrinsics[9] = {0};
  bool held[9] = {false};
  double corner_px = 0;  // px, the noise the sigmas were stated at
  bool warped = false;   // the target's warp estimated (and chosen), warp (m)
  double warp[2] = {0, 0};
  std::vector<CameraOnlyImage> images;
  Pose X, Z;                        // hand_eye: T_tool_cam, T_base_target (eye_to_hand: T_base_cam, T_tool_target)
  double robot_rotation_rad = 0;    // hand_eye, robot_poses: estimated: the robot noise of the solve (rad, m)
  double robot_position_m = 0;
};

// A candidate model of a selection by BIC (the lens selection, the board-warp selection): its parameters, its
// rows and its sum of squared errors (pixel or whitened) on the corners both candidates share.
struct ModelScore {
  long parameters = 0, rows = 0;
  double ss = 0, bic = 0;
};
// BIC of both candidates (k[0] the smaller model, k[1] the larger): ss / sigma^2 + parameters * ln(rows),
// sigma^2 = ss / (rows - parameters) of the larger.
void ScoreByBic(ModelScore k[2]);
// A candidate's parameters, rows, RMS (under `rms_key`) and BIC for result.yaml's selection nodes.
YAML::Node CandidateNode(const ModelScore& k, const char* rms_key);
// result.yaml warp_selection: (camera_only with one camera or several, hand_eye): the choice, the criterion, each
// candidate's parameters, rows, RMS (under `rms_key`: rms_px for pixel errors, rms_whitened for whitened ones) and
// BIC, the warped model's warp (m) and bic_flat_minus_warped.
YAML::Node WarpSelectionNode(const ModelScore& flat, const ModelScore& warped, const double warp[2],
                             const std::string& criterion, const char* rms_key);

struct BoardWarp;      // residuals/station_residual.h
class ResidualStats;  // problem/result_builder.h

// A station's robot rows (robot_poses: estimated) in the residual statistics: the rotation error
// Log(R_meas^T R_est) (rad) at sigma_rot and the position error (m) at sigma_pos, under the keys robot_rotation and
// robot_position; returns the squared rotation error (rad^2).
double AddStationRobotResiduals(const Pose& measured, const Pose& estimated, double sigma_rot, double sigma_pos,
                                ResidualStats* stats);
// target_warp: estimate or auto — true with the extent of the dataset's target for the warp (BoardWarp) in *w.
// A target the warp does not apply to (not planar, z != 0, or not spanning both of its axes): with estimate an
// InputError naming the configuration's key; with auto false, and *why says so (the target is taken as given).
bool TargetWarpExtent(const Dataset& d, const StaticConfig& c, BoardWarp* w, std::string* why);
// result.yaml warp_selection: of target_warp: auto on such a target: chosen flat and the reason.
YAML::Node WarpNotApplicableNode(const std::string& why);

// Solves the problem the configuration names; result.yaml content with method camera_only or hand_eye. With
// `residuals_csv`, also the content of residuals_camera.csv: stamp_ns, corner_id, u, v, du, dv (px, du = u_pred -
// u_meas) and outlier (1: rejected by the outlier rounds) for every corner of the images used. One camera: a
// dataset with several (more_cameras:) is an InputError; camera_rig.h's SolveStaticCameras and
// SolveStaticProblem take any number (camera_only of several cameras is the rig solve there).
// `solution` (camera_only): filled with the solve's state.
Result SolveStatic(const Dataset& d, const StaticConfig& c, std::string* residuals_csv = nullptr,
                   CameraOnlySolution* solution = nullptr);

}  // namespace rigcal
