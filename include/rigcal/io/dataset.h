// A rigcal dataset in memory: what problems/<name>/problem.yaml and its CSV
// files hold (format documented in problems/README.md).
//
// Time: integer nanoseconds, each stream on its own clock (camera and IMU on
// the PC clock, robot poses on the robot controller's clock). Poses are
// T_base_tool (tool in base): p_base = q * p_tool + p. Quaternions are Eigen's.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "rigcal/core/pose.h"

namespace rigcal {

// The index of the first of `points` (target frame, m) off the target's own z = 0 plane by more than `tol` (m), or
// -1 when every one lies on it: the planar target Zhang's method and the board warp need.
inline int FirstPointOffPlane(const std::vector<Eigen::Vector3d>& points, double tol) {
  for (size_t i = 0; i < points.size(); ++i)
    if (!(std::abs(points[i].z()) <= tol)) return static_cast<int>(i);
  return -1;
}

struct TargetSpec {
  std::string type = "checkerboard";  // "checkerboard" or "points"
  int rows = 0;                       // inner corners along the target y axis
  int cols = 0;                       // inner corners along the target x axis
  double square = 0.0;                // m
  std::string points_file;            // for type "points": CSV of id, x, y, z [m]
  // point_in_target for every corner id (checkerboard: id = row * cols + col,
  // at (col * square, row * square, 0)).
  std::vector<Eigen::Vector3d> points;
};

// Intrinsics published with the source data (the camera maker's or the dataset's own calibration), for a solver
// to hold or to use as a prior (problem.yaml camera.nominal_intrinsics). Not an estimate of rigcal's.
struct NominalIntrinsics {
  std::string model = "pinhole-radtan";  // lens model of `values`; always the camera's model
  // The camera.intrinsics block layout, 9 entries: pinhole-radtan fx fy cx cy (px) k1 k2 p1 p2 k3;
  // equidistant fx fy cx cy (px) k1 k2 k3 k4 and a 0 (problem.yaml lists 8 values for it).
  Eigen::Matrix<double, 9, 1> values = Eigen::Matrix<double, 9, 1>::Zero();
  std::string source;  // where they come from (file and key), for the reader and the report
};

struct CameraSpec {
  std::string model = "pinhole-radtan";  // or "equidistant"
  int width = 0;                         // px
  int height = 0;                        // px
  std::string detections_file;           // CSV, one line per corner
  std::optional<NominalIntrinsics> nominal_intrinsics;  // absent: the source carries none
};

// All target corners seen in one image.
struct ImageObs {
  int64_t stamp_ns = 0;                // PC clock
  std::vector<int> ids;                // corner ids into TargetSpec::points
  std::vector<Eigen::Vector2d> uv;     // px, (0,0) = centre of the upper-left pixel
};

struct ImuSample {
  int64_t stamp_ns = 0;                // PC clock
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // rad/s, IMU frame
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // m/s^2, IMU frame (specific force)
};

struct RobotPose {
  int64_t stamp_ns = 0;                // robot clock
  Pose T_base_tool;
};

// A camera-from-target pose from the camera's own target tracker (the pose_only problem's measurement;
// problems/README.md, cam0_target_poses.csv): p_cam = T_cam_target * p_target.
struct TargetPoseObs {
  int64_t stamp_ns = 0;                // PC clock
  Pose T_cam_target;
};

// Camera k >= 1 of a rig with several cameras (problem.yaml more_cameras:, in order: camera 1, 2, ...). Camera 0 is
// Dataset::camera with Dataset::images. Each camera has its own lens model, size, detections file (camK_corners.csv)
// and nominal intrinsics; its images are stamped on the PC clock and see the dataset's one target.
struct CameraData {
  CameraSpec spec;
  std::vector<ImageObs> images;
};

// Noise figures of the sensors (datasheet-like; the solver's configuration may override).
struct NoiseSpec {
  double corner_px = 0.5;                 // px, std of each corner coordinate
  double gyro_noise_density = 1.7e-4;     // rad/s/sqrt(Hz)
  double accel_noise_density = 2.0e-3;    // m/s^2/sqrt(Hz)
  double gyro_bias_random_walk = 0.0;     // rad/s^2/sqrt(Hz)
  double accel_bias_random_walk = 0.0;    // m/s^3/sqrt(Hz)
  double robot_position_m = 1e-4;         // m, std per axis
  double robot_rotation_rad = 1e-4;       // rad, std per axis
};

// A calibration mark on the target sheet touched with the tool tip.
struct CalibrationMark {
  std::string name;
  Eigen::Vector3d point_in_target = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d measured_in_base = Eigen::Vector3d::Zero();  // m, tool tip position
};

// One phase of the robot program (robot clock, seconds from its first pose).
struct ProtocolSegment {
  std::string kind;        // "time_sync" (the prefix sine), "still", "axis" (single-axis excitation), "experiment"
  std::string axis;        // x, y, z (translation along tool axes; for time_sync: base axes), roll, pitch, yaw; "" otherwise
  double start = 0.0;      // s, robot clock
  double duration = 0.0;   // s
  double frequency = 0.0;  // Hz (sine segments)
  double amplitude = 0.0;  // m or rad (peak)
};

struct Dataset {
  std::string name;
  std::string dir;           // folder of problem.yaml
  std::string problem_file;  // path of problem.yaml
  TargetSpec target;
  CameraSpec camera;
  std::vector<ImageObs> images;
  std::vector<CameraData> more_cameras;  // cameras 1, 2, ... (empty: one camera)
  std::vector<ImuSample> imu;
  std::vector<RobotPose> robot;
  std::vector<TargetPoseObs> target_poses;  // optional: camera-from-target poses (PC clock)
  bool robot_discrete = false;    // robot poses are discrete stations (no continuous motion)
  // eye_in_hand: the camera rides on the tool (T_tool_cam, T_base_target); eye_to_hand: the camera is fixed in the
  // cell and the target rides on the tool (T_base_cam, T_tool_target). problem.yaml `rig:`, default eye_in_hand.
  std::string rig = "eye_in_hand";
  NoiseSpec noise;
  double gravity_magnitude = 9.81;  // m/s^2
  std::vector<CalibrationMark> marks;
  double marks_sigma = 0.01;        // m, per axis
  std::vector<ProtocolSegment> protocol;
  std::string imu_file;             // paths (relative to dir) as written in problem.yaml
  std::string robot_file;
  std::string target_poses_file;    // "" when none
  std::string ground_truth_file;    // "" when none

  bool has_camera() const { return !images.empty(); }
  bool has_imu() const { return !imu.empty(); }
  bool has_robot() const { return !robot.empty(); }
  bool has_target_poses() const { return !target_poses.empty(); }
  int camera_count() const { return has_camera() ? 1 + static_cast<int>(more_cameras.size()) : 0; }
  // Camera k (0 = camera / images) and its images.
  const CameraSpec& camera_spec(int k) const { return k == 0 ? camera : more_cameras.at(k - 1).spec; }
  const std::vector<ImageObs>& images_of(int k) const { return k == 0 ? images : more_cameras.at(k - 1).images; }
  // The dataset as camera k alone, in camera 0's place: its spec and images with the target, the noise and the
  // files' names, without the other cameras and without the IMU, robot and target-pose streams (a camera-only view
  // for a camera's own start or solve).
  Dataset CameraAlone(int k) const {
    Dataset dk;
    dk.name = name;
    dk.dir = dir;
    dk.problem_file = problem_file;
    dk.target = target;
    dk.camera = camera_spec(k);
    dk.images = images_of(k);
    dk.rig = rig;
    dk.noise = noise;
    dk.gravity_magnitude = gravity_magnitude;
    return dk;
  }
};

// The result.yaml prefix of camera k's parameters: "" for camera 0 (camera.fx, T_tool_cam, ...), "camK." otherwise
// (cam1.camera.fx); and the name of its detections file, camK_corners.csv.
inline std::string CameraPrefix(int k) { return k == 0 ? "" : "cam" + std::to_string(k) + "."; }
inline std::string CornersFileName(int k) { return "cam" + std::to_string(k) + "_corners.csv"; }

// The two hand-eye poses a rig estimates and the robot side S of its chain T_cam_target = (S X)^-1 Z:
//   eye_in_hand: X = T_tool_cam, Z = T_base_target, S = T_base_tool;
//   eye_to_hand: X = T_base_cam, Z = T_tool_target, S = T_base_tool^-1 (the camera fixed in the base, the target on
//   the tool). The names are those of result.yaml and ground_truth.yaml.
struct HandEyeRig {
  bool eye_to_hand = false;
  std::string x_name = "T_tool_cam", z_name = "T_base_target";
  const char* name() const { return eye_to_hand ? "eye_to_hand" : "eye_in_hand"; }
  Pose Station(const Pose& T_base_tool) const { return eye_to_hand ? T_base_tool.Inverse() : T_base_tool; }
};
// Of problem.yaml's `rig:` value ("eye_in_hand" or "eye_to_hand").
inline HandEyeRig HandEyeRigOf(const std::string& rig) {
  if (rig == "eye_to_hand") return {true, "T_base_cam", "T_tool_target"};
  return {};
}

// For the problems that take one camera (all but camera_only, joint and camera_imu): an InputError naming problem.yaml's more_cameras key
// when the dataset has several. `problem` names the problem in the message.
void RequireOneCamera(const Dataset& d, const std::string& problem);

// Fills target.points from rows, cols, square (checkerboard).
void MakeCheckerboardPoints(TargetSpec* target);

// Reads and validates problems/<name>/problem.yaml and its files; throws
// InputError (file and line or key) on any bad input. Writes nothing.
Dataset LoadDataset(const std::string& problem_yaml);

// Writes problem.yaml and the CSV files into `dir` (an existing folder,
// normally an OutputDir's staging folder). File names: problem.yaml,
// imu0.csv, robot_poses.csv, cam0_corners.csv (camK_corners.csv for camera K), cam0_target_poses.csv. A dataset without
// a target (target.type "", only robot and target poses) is written without a target section.
void WriteDataset(const Dataset& dataset, const std::string& dir);

}  // namespace rigcal
