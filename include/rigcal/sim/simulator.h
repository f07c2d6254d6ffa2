// The simulator of the seed's experiment (DESIGN.md): a robot-carried camera + IMU observing a checkerboard
// on the floor, with every sensor on its own clock.
//
// Ground truth and measurement models (the solver's model, DESIGN.md, exactly):
//   clock      t_robot = (1 + clock.drift) * t_pc + clock.offset, t_pc = PC stamp in s (absolute, stamp_ns * 1e-9);
//              camera image stamped t_c was exposed at PC time t_c - clock.camera_latency.
//   robot      pose k at robot stamp k / robot_rate (k = 0 at the motion start):
//              p_meas = p(t) + n_p, R_meas = Exp(n_r) R(t), n ~ N(0, sigma^2 I) per axis.
//   IMU        sample at PC stamp t_i, t = t_robot(t_i): PredictImu() (models/imu_model.h) from the trajectory's
//              analytic ToolState, + white noise of std density * sqrt(imu_rate) per axis, + bias
//              b_i: b_0 from the truth; with a random-walk density rw (imu.gyro_bias_random_walk in
//              rad/s^2/sqrt(Hz), imu.accel_bias_random_walk in m/s^3/sqrt(Hz)) b_{i+1} = b_i + rw sqrt(dt) n_i,
//              n_i ~ N(0, I) from a random stream of its own. The truth's bias is b_0, the value at the first PC
//              stamp (DESIGN.md); the path b_i is SimOutput::bias_path (kBiasPathFile beside ground_truth.yaml).
//   camera     image at PC stamp t_c, t = t_robot(t_c - latency):
//              T_cam_target = (T_base_tool(t) T_tool_cam)^-1 T_base_target, u = Project(intrinsics, T_cam_target X)
//              + N(0, corner_px^2) per coordinate (white, or per corner an AR(1) process over the images with
//              correlation time corner_noise_correlation); corners behind the camera or outside [0, width-1] x
//              [0, height-1] dropped; images with fewer than min_corners corners dropped.
//   gravity    g_base = Exp([tilt_x, tilt_y, 0]) (0, 0, -magnitude)  (GravityFromTilt), unless overridden.
//   marks      measured_in_base = T_base_target point_in_target + N(0, sigma^2 I).
// The tool's home pose (at rest outside the program) puts the camera `home_height` m above the board's
// centre, tool z pointing down (R_home = Rz(yaw of the target x axis) Rx(pi)).
// Eye-to-hand rigs (rig: eye_to_hand): the camera fixed in the base, the board and the IMU on the tool:
//   camera     T_cam_target = T_base_cam^-1 T_base_tool(t) T_tool_target
//   IMU        PredictImu with the target in place of the camera (T_tool_target, T_target_imu)
// and the home pose puts the board's centre home_height in front of the camera on its optical axis.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/models/camera.h"
#include "rigcal/sim/trajectory.h"

namespace rigcal {

// Every ground-truth scalar of DESIGN.md. Poses as [tx, ty, tz, rx, ry, rz] (p_a_b in m, rotation vector of
// R_a_b in rad).
struct SimTruth {
  double intrinsics[kNumIntrinsics] = {650.0, 648.0, 641.3, 508.7, -0.12, 0.08, 4e-4, -3e-4, -0.02};
  double T_tool_cam[6] = {0.021, -0.034, 0.052, 0.021, -0.016, 0.035};
  double T_base_target[6] = {0.6, 0.05, 0.004, 0.0043, -0.0031, 0.4363};
  double T_cam_imu[6] = {0.003, -0.002, 0.12, 0.017, -0.011, 0.026};
  double accel_M[6] = {1.002, 0.0012, 0.997, -0.0021, 0.0016, 1.0015};  // M00, M10, M11, M20, M21, M22
  // gyro M, row-major M00 .. M22
  double gyro_M[9] = {0.9985, 0.0021, -0.0012, -0.0017, 1.0027, 0.0009, 0.0019, -0.0011, 0.9968};
  double accel_bias[3] = {0.045, -0.031, 0.078};    // m/s^2
  double gyro_bias[3] = {0.0021, -0.0013, 0.0017};  // rad/s
  double gravity[3] = {0.0, 0.0, -9.81};            // m/s^2, in base
  double clock_offset = -3.7;                       // s
  double clock_drift = 0.0;                         // 1
  double camera_latency = 0.0;                      // s
  // Cameras 1, 2, ... (the configuration's more_cameras:): each rides with camera 0, p_cam0 = T_cam0_cam p_cam.
  struct Camera {
    LensModel lens = LensModel::kPinholeRadTan;
    double intrinsics[kNumIntrinsics] = {650.0, 648.0, 641.3, 508.7, -0.12, 0.08, 4e-4, -3e-4, -0.02};
    double T_cam0_cam[6] = {0.12, 0.0, 0.0, 0.0, 0.0, 0.0};  // m, rad
    double camera_latency = 0.0;                            // s
  };
  std::vector<Camera> cams;
};

struct TruthBinding {
  std::string name;
  double* value;
  std::string unit;
};
// The DESIGN.md name, storage and unit of every scalar of `truth` (camera names follow `lens`; the three poses are
// named by the rig, SimPoseName; camera k >= 1: camK.camera.fx .., T_cam0_camK.tx .. rz, camK.clock.camera_latency).
std::vector<TruthBinding> BindTruth(SimTruth* truth, LensModel lens, bool eye_to_hand = false);
std::vector<TruthValue> TruthList(const SimTruth& truth, LensModel lens, bool eye_to_hand = false);
// The name of SimTruth's pose slot 0, 1, 2 (T_tool_cam, T_base_target, T_cam_imu; eye_to_hand: T_base_cam,
// T_tool_target, T_target_imu), as in the configuration, ground_truth.yaml and result.yaml.
const char* SimPoseName(bool eye_to_hand, int slot);

struct SimMark {
  std::string name;
  Eigen::Vector3d point_in_target = Eigen::Vector3d::Zero();  // m
};

struct SimConfig {
  std::string file;  // where it was read from ("" for defaults)
  uint64_t seed = 1;
  std::string name = "seed_protocol";
  // rig: eye_to_hand: the camera fixed in the base, the target and the IMU on the tool. SimTruth's pose slots
  // T_tool_cam, T_base_target, T_cam_imu then hold T_base_cam, T_tool_target, T_target_imu (SimPoseName); the
  // camera sees T_cam_target = T_base_cam^-1 T_base_tool(t) T_tool_target, the IMU hangs from the target; no marks.
  bool eye_to_hand = false;
  double camera_rate = 30.0;  // Hz
  double imu_rate = 200.0;    // Hz
  double robot_rate = 100.0;  // Hz
  double pc_lead = 1.5;       // s, PC logging starts this long before the robot's motion
  double pc_tail = 1.0;       // s, and ends this long after it
  TrajectoryOptions trajectory;
  double home_height = 0.6;  // m, camera above the board centre at rest
  // Camera.
  LensModel lens = LensModel::kPinholeRadTan;
  int width = 1280;        // px
  int height = 1024;       // px
  double corner_px = 0.3;  // px, std per coordinate
  // s, correlation time of each corner's noise over the images (camera.corner_noise_correlation; 0: white): an AR(1)
  // process per target corner, as a lens or target model a little off gives along a slowly changing view.
  double corner_correlation_s = 0.0;
  int min_corners = 8;     // images with fewer corners are dropped
  // Cameras 1, 2, ... (more_cameras:; their lens, intrinsics, pose and latency in nominal.cams): the image size of
  // each. They expose at camera 0's stamps (each its own latency), with camera 0's corner noise and min_corners.
  struct CameraSize {
    int width = 1280, height = 1024;  // px
    double corner_px = -1;            // px, its own corner noise (more_cameras[k].corner_noise); < 0: camera 0's
  };
  std::vector<CameraSize> more_cameras;
  // Target (checkerboard on the floor).
  int target_rows = 6;          // inner corners along target y
  int target_cols = 9;          // inner corners along target x
  double target_square = 0.06;  // m
  // IMU noise.
  double gyro_noise_density = 1.7e-4;   // rad/s/sqrt(Hz)
  double accel_noise_density = 2.0e-3;  // m/s^2/sqrt(Hz)
  double gyro_bias_random_walk = 0.0;   // rad/s^2/sqrt(Hz)
  double accel_bias_random_walk = 0.0;  // m/s^3/sqrt(Hz)
  // Gravity (nominal; the truth vector derives from these unless overridden).
  double gravity_magnitude = 9.81;             // m/s^2
  double gravity_tilt[2] = {0.0021, -0.0014};  // rad, base tilt about base x and y
  // Robot.
  double robot_position_noise = 1e-4;  // m, std per axis
  double robot_rotation_noise = 1e-4;  // rad, std per axis
  // Calibration marks.
  double marks_sigma = 0.01;  // m, std per axis
  std::vector<SimMark> marks = {{"A", Eigen::Vector3d(-0.06, -0.06, 0.0)}, {"B", Eigen::Vector3d(0.54, -0.06, 0.0)}};
  // Outliers.
  double corner_outlier_fraction = 0.0;  // fraction of corners replaced by gross outliers
  double corner_outlier_min_px = 20.0;   // px, outlier displacement range
  double corner_outlier_max_px = 60.0;   // px
  double imu_outlier_fraction = 0.0;     // fraction of IMU samples spiked
  double imu_gyro_spike = 0.5;           // rad/s, spike size per axis (random sign)
  double imu_accel_spike = 5.0;          // m/s^2
  bool quiet = false;                    // no progress output
  // Ground truth: nominal values from the keys above, then `truth:` overrides (DESIGN.md names).
  SimTruth nominal;
  std::vector<std::pair<std::string, double>> truth_overrides;

  SimTruth EffectiveTruth() const;  // nominal + overrides
};

// Reads a simulation configuration (strict: unknown keys rejected; every key optional with the defaults
// above). Throws InputError naming the file and key.
SimConfig LoadSimConfig(const std::string& path);
SimConfig ParseSimConfig(const YamlMap& yaml);
// The effective configuration as YAML (readable by LoadSimConfig; every key written out).
std::string SimConfigToYaml(const SimConfig& config);

// The IMU biases in force at one IMU sample (the random walk's path).
struct ImuBiasSample {
  int64_t stamp_ns = 0;                                  // PC clock, the IMU sample's stamp
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();   // rad/s
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // m/s^2
};

struct SimOutput {
  Dataset dataset;
  std::vector<TruthValue> truth;
  SimTrajectory trajectory;
  SimTruth truth_model;
  std::vector<ImuBiasSample> bias_path;  // one per IMU sample with a random walk configured, else empty
};

// The bias path's file in the dataset folder, beside ground_truth.yaml (written when the path is not empty),
// and its CSV text: stamp [ns], gyro bias x, y, z [rad/s], accelerometer bias x, y, z [m/s^2].
constexpr char kBiasPathFile[] = "ground_truth_imu_bias.csv";
std::string BiasPathCsv(const std::vector<ImuBiasSample>& path);

// The tool's rest pose for a truth (camera home_height above the board centre, looking down; eye_to_hand: the
// board's centre home_height in front of the fixed camera, on its optical axis, the board's axes along the camera's).
Pose HomePose(const SimConfig& config, const SimTruth& truth);

// Deterministic for a given config (seed included).
SimOutput Simulate(const SimConfig& config);

}  // namespace rigcal
