// camera_only and hand_eye with several cameras (problem.yaml more_cameras:). camera_only: a multi-camera (stereo)
// calibration with board poses shared by the cameras at the same instants (configs/camera_only.yaml, the same keys
// as one camera); hand_eye below.
//
// Unknowns: every camera's intrinsics (each its own lens model, models/camera.h layout), the pose of camera k in
// camera 0 for k >= 1, T_cam0_camk (p_cam0 = T_cam0_camk p_camk), and one board pose per instant,
// T_cam0_target_i. An instant is one stamp: the images of every camera with that stamp (synchronised cameras,
// paired by the importer).
// Camera k's corner j at instant i, target point X_j:
//   u = Project(intrinsics_k, T_cam0_camk^-1 T_cam0_target_i X_j)   (residuals/station_residual.h:
//       RigBoardPoseResidual; camera 0: BoardPoseResidual),
//   r = (u - u_meas) / sigma_k.
// The solve, in three stages:
//  1. camera_only on each camera alone, with the configuration's policy (Zhang's start, lens selection, outlier
//     rounds, pixel noise): camera k's intrinsics and held entries, its pixel noise sigma_k and its inlier corners.
//  2. T_cam0_camk starts at the mean over the instants both cameras see of T_cam0_target_i T_camk_target_i^-1
//     (quaternions averaged with their signs aligned, translations averaged); an instant camera 0 does not see
//     starts from the first camera that does. A camera that shares no instant with camera 0 is an input error.
//  3. everything in one problem (problem layer; board poses eliminated as 6x6 blocks in the covariance). With
//     noise.estimate_from_residuals (the default) the covariance is scaled by the joint problem's variance factor
//     chi2 / (rows - parameters), the sigma_k being the single-camera a-posteriori figures.
// Names in result.yaml: camera 0 keeps camera.fx ...; camera k has camK.camera.fx ... and T_cam0_camK.tx .. rz
// (rotation vector of R_cam0_camk, rad; translation m). result.yaml cameras: the per-camera figures and each
// camera's stage-1 lens selection and outliers. Residual files: residuals_camera.csv (camera 0) and
// residuals_camK.csv, returned in Result::files except camera 0's (in *residuals_csv).
// Projection uncertainty: per camera from its intrinsics' covariance alone (result.yaml projection_uncertainty and
// projection_uncertainty_camK, the grids in projection_uncertainty.csv / projection_uncertainty_camK.csv);
// camera_only with one camera propagates the board poses too (mrcal's mean frames).
//
// hand_eye with several cameras (robot stations, configs/hand_eye.yaml; a stereo head on the tool, or cameras fixed
// in the cell for eye_to_hand): the same three stages with the robot's chain in place of the board poses. Camera
// 0 keeps X and Z (T_tool_cam, T_base_target; eye_to_hand T_base_cam, T_tool_target) and camera k sees the target
// through T_cam0_camk:
//   T_camk_target = T_cam0_camk^-1 (S_i X)^-1 Z   (residuals/station_residual.h: RigStationResidual),
// S_i the station's T_base_tool (eye_to_hand its inverse). An instant is a station: the images with its stamp.
//  1. hand_eye on each camera alone (Zhang, Shah's hand-eye, lens selection, outlier rounds, the robot noise's
//     variance components): camera k's intrinsics, pixel noise, inlier corners and X_k.
//  2. T_cam0_camk = X_0^-1 X_k (the robot ties the cameras together: no instant needs to be shared); X, Z camera
//     0's; with robot_poses: estimated each station starts at the robot's measurement.
//  3. one problem: every camera's corners, and with robot_poses: estimated one station pose per station with its
//     robot rows once (StationMeasurementResidual at camera 0's robot noise from stage 1), eliminated as 6x6 blocks
//     in the covariance. Warp selection, variance factor and time-correlation check as camera_only.
// result.yaml: method hand_eye, rig, X and Z under their names, T_cam0_camK, stations: (each station's measured
// and estimated T_base_tool and the cameras that saw it) in place of instants:.
#pragma once

#include <string>

#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/static_problems.h"

namespace rigcal {

Result SolveCameraRig(const Dataset& d, const StaticConfig& c, std::string* residuals_csv);

// The static problems (camera_only, hand_eye) for any number of cameras: SolveCameraRig on a dataset with several,
// SolveStatic otherwise.
Result SolveStaticCameras(const Dataset& d, const StaticConfig& c, std::string* residuals_csv = nullptr);
// The same from a configuration file (what `rigcal solve --config` and crossval run).
Result SolveStaticProblem(const Dataset& d, const std::string& config_path, bool quiet,
                          std::string* residuals_csv = nullptr);

}  // namespace rigcal
