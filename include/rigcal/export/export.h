// Exports of a rigcal result.yaml to the files other tools read.
//
// Formats (ExportFormat):
//   opencv  cv::FileStorage YAML: camera_matrix (3x3), distortion_coefficients (1x5: k1 k2 p1 p2 k3),
//           image_width, image_height; and the camera's pose on the robot when the result has one: T_base_cam
//           (eye-to-hand: p_base = T_base_cam * p_cam, m) or T_tool_cam (eye-in-hand), 4x4.
//   kalibr  camchain-imucam style YAML: cam0 {T_cam_imu (4x4, p_cam = T_cam_imu * p_imu, rigcal's T_cam_imu),
//           intrinsics [fu fv pu pv], distortion_model radtan, distortion_coeffs [k1 k2 p1 p2], camera_model
//           pinhole, resolution [w h], timeshift_cam_imu, rostopic, cam_overlaps} and an imu0 block in Kalibr's
//           imu.yaml style (T_i_b, noise densities, random walks, update_rate) with the estimated IMU intrinsics.
//           Kalibr's radtan has no k3: the export refuses a k3 that moves some pixel of the image by more than
//           ExportOptions::k3_tolerance_px (max over the image corners of max(fx, fy) |k3| r^7, r the normalised
//           radius of the corner) unless ExportOptions::force, which drops k3 and reports a warning.
//           Time shift: Kalibr defines t_imu = t_cam + timeshift_cam_imu (the IMU-clock time of an image's
//           instant). rigcal's camera and IMU share the PC clock and an image's true instant is
//           t_true = t_cam_stamp - clock.camera_latency on that clock, so timeshift_cam_imu = -clock.camera_latency
//           (0 when the result has no latency).
//   ros     camera_info YAML (camera_calibration_parsers): image_width, image_height, camera_name, camera_matrix,
//           distortion_model plumb_bob, distortion_coefficients (1x5), rectification_matrix (identity: monocular),
//           projection_matrix [K | 0] (the rectified image keeps the same K).
//   mrcal   .cameramodel (a Python literal): lensmodel LENSMODEL_OPENCV5, intrinsics [fx fy cx cy k1 k2 p1 p2 k3],
//           imagersize [w h], extrinsics rt_cam_ref = [rotation vector of R_cam_ref, t_cam_ref] with the reference
//           frame chosen by ExportOptions::mrcal_reference: "cam" (6 zeros), "tool" (T_cam_tool = T_tool_cam^-1)
//           or "imu" (T_cam_imu).
//   ros-tf  the camera's pose on the robot as a static transform, for tf2_ros' static_transform_publisher (ROS 2
//           command line, ROS 1 beside it, and a static_transforms YAML list): eye-to-hand results give
//           T_base_cam (parent = ExportOptions::parent_frame, default base_link), eye-in-hand ones T_tool_cam
//           (default tool0); child = ExportOptions::child_frame (default <camera_name>_optical_frame: rigcal's
//           camera frame is the optical one, z forward, x right, y down). Translation in m, quaternion x y z w of
//           R_parent_child. No intrinsics needed.
//   opencv-stereo  cv::FileStorage YAML of a pair of cameras of a multi-camera result, camera 0 and camera k
//           (ExportOptions::camera, default 1): image_width_0/1, image_height_0/1, camera_matrix_0/1,
//           distortion_coefficients_0/1 and R, T as cv::stereoCalibrate gives them (p_camk = R p_cam0 + T, T in m:
//           R, T = T_camk_cam0 = T_cam0_camk^-1), for cv::stereoRectify (cv::fisheye::stereoRectify for
//           equidistant lenses).
// Several cameras (results with camK.camera.* and T_cam0_camK): ExportOptions::camera picks the camera the
// one-camera formats export (0 by default). The opencv file of camera k > 0 also has T_cam0_camK (4x4, m); mrcal's
// reference "cam" is then camera 0's frame (rt_cam_ref = T_camk_cam0, zeros for camera 0), so that the models of
// all cameras load with their relative poses; kalibr without an IMU in the result writes a camchain (Kalibr's
// kalibr_calibrate_cameras output): every camera with its intrinsics, camera k > 0 with T_cn_cnm1 =
// T_camk_cam(k-1) (p_cn = T_cn_cnm1 p_cnm1) and cam_overlaps.
// All the camera files use OpenCV's pixel convention ((0, 0) = centre of the upper-left pixel), as rigcal does, so the
// intrinsics need no shift. Only the pinhole-radtan lens model is exported (an equidistant result is refused).
//
// The image size comes from ExportOptions::width/height when given, else from the dataset named by result.yaml's
// `dataset:` (a path of problem.yaml: as written, or relative to the result file's folder).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {

enum class ExportFormat { kOpenCv, kKalibr, kRos, kMrcal, kRosTf, kOpenCvStereo };

// "opencv", "kalibr", "ros", "mrcal", "ros-tf", "opencv-stereo"; InputError ("command line", option --format)
// otherwise.
ExportFormat ParseExportFormat(const std::string& name);
const char* ExportFormatName(ExportFormat format);

struct ExportOptions {
  int width = 0;   // px; 0: from the dataset
  int height = 0;  // px; 0: from the dataset
  bool force = false;                   // kalibr: drop a k3 beyond k3_tolerance_px instead of refusing
  double k3_tolerance_px = 0.01;        // px, largest image displacement of dropping k3 that is accepted
  std::string camera_name = "cam0";     // ros camera_name
  std::string mrcal_reference = "cam";  // "cam", "tool" or "imu"
  std::string parent_frame;             // ros-tf: "" = base_link (T_base_cam) or tool0 (T_tool_cam)
  std::string child_frame;              // ros-tf: "" = <camera_name>_optical_frame
  int camera = -1;                      // several cameras: which one (-1: 0, for opencv-stereo 1)
};

// What the dataset adds to an export (all optional).
struct ExportCameraInfo {
  int width = 0, height = 0;  // px
  std::string lens_model;
};
struct ExportDatasetInfo {
  std::string path;  // "" when no dataset was found
  int width = 0, height = 0;  // camera 0's
  std::string lens_model;     // camera 0's
  std::vector<ExportCameraInfo> cameras;  // every camera, 0 first
  NoiseSpec noise;
  double imu_rate_hz = 0.0;  // 0 when the dataset has no IMU
};

struct ExportOutput {
  std::string text;                   // the file's contents
  std::vector<std::string> warnings;  // e.g. k3 dropped
  std::vector<std::string> inputs;    // files read (the result, the dataset)
};

// Finds and reads the dataset named by `result.dataset` (see above); nullopt when it is not found.
// InputError when it exists but is malformed.
std::optional<ExportDatasetInfo> FindExportDataset(const Result& result, const std::string& result_path);

// The export text. `result_path` names the result in messages. InputError when the result cannot give the format
// (no camera intrinsics, no T_cam_imu for kalibr, no image size, an equidistant lens, k3 for kalibr).
ExportOutput ExportResult(const Result& result, const std::string& result_path, ExportFormat format,
                          const ExportOptions& options, const std::optional<ExportDatasetInfo>& dataset);

// Reads result.yaml (and its dataset when it can be found), exports, and writes `out_path` through
// WriteFileAtomic (refusing to write over the result or the dataset). Returns the warnings.
std::vector<std::string> ExportResultFile(const std::string& result_path, ExportFormat format,
                                          const ExportOptions& options, const std::string& out_path);

}  // namespace rigcal
