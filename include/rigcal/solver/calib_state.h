// The joint problem's unknowns in memory, in the layouts of the residuals
// (residuals/*.h), plus the time references that relate solver time to the
// streams' nanosecond stamps.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/models/camera.h"
#include "rigcal/models/spline.h"

namespace rigcal {

// An IMU bias as a random walk (README, IMU biases as random walks): knots at PC solver times t0 + k dt,
// k = 0 .. knots() - 1, the bias linear between them (the conditional mean of a Wiener process given its knots),
// the prior between neighbours (b_k+1 - b_k) / (density sqrt(dt)). Knot 0 is the state's constant-bias array
// (CalibState::gyro_bias / accel_bias: result.yaml imu.*.bias.* are the bias at the first IMU sample), knots 1 ..
// are `rest`. Empty `rest`: the bias is constant over the recording.
struct BiasWalk {
  double t0 = 0, dt = 0;
  double density = 0;  // the prior's: rad/s^2/sqrt(Hz) (gyro), m/s^3/sqrt(Hz) (accelerometer)
  std::vector<std::array<double, 3>> rest;
  bool on() const { return !rest.empty(); }
  int knots() const { return static_cast<int>(rest.size()) + 1; }
  // The interval k (0 .. knots() - 2) of PC solver time t and the weight of knot k + 1 (clamped to [0, 1]).
  void Locate(double t, int* k, double* lambda) const;
};

// Eye-to-hand rigs (problem.yaml rig: eye_to_hand; the camera fixed in the base, the target and the IMU on the
// tool) use the same three pose slots with other meanings (HandEyeRig in io/dataset.h):
//   slot           eye_in_hand      eye_to_hand
//   q/p_tool_cam   T_tool_cam       T_base_cam
//   q/p_base_target T_base_target   T_tool_target
//   q/p_cam_imu    T_cam_imu        T_target_imu
// so that T_cam_target = (S X)^-1 Z with S = T_base_tool (eye_in_hand) or T_base_tool^-1 (eye_to_hand), and the
// IMU hangs from the pose the tool carries (its "mount": T_tool_cam, or T_tool_target): T_tool_imu = mount * slot 3.
// Camera k >= 1 of a rig with several cameras (problem.yaml more_cameras:; residuals/rig_image_residual.h): its
// lens and intrinsics, its pose in camera 0 (p_cam0 = T_cam0_camk p_camk) and its latency (s, as clock[2] is camera
// 0's). result.yaml: camK.camera.fx .., T_cam0_camK.tx .. rz, camK.clock.camera_latency.
struct ExtraCamera {
  LensModel lens = LensModel::kPinholeRadTan;
  double intrinsics[kNumIntrinsics] = {0};
  double q_cam0_cam[4] = {0, 0, 0, 1}, p_cam0_cam[3] = {0, 0, 0};
  double latency[1] = {0};
  Pose T_cam0_cam() const;
};

struct CalibState {
  bool eye_to_hand = false;
  LensModel lens = LensModel::kPinholeRadTan;
  double intrinsics[kNumIntrinsics] = {0};
  double q_tool_cam[4] = {0, 0, 0, 1}, p_tool_cam[3] = {0, 0, 0};
  double q_base_target[4] = {0, 0, 0, 1}, p_base_target[3] = {0, 0, 0};
  double q_cam_imu[4] = {0, 0, 0, 1}, p_cam_imu[3] = {0, 0, 0};
  double gyro_M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, gyro_bias[3] = {0, 0, 0};
  double accel_M[6] = {1, 0, 1, 0, 0, 1}, accel_bias[3] = {0, 0, 0};
  double gravity_tilt[2] = {0, 0};
  // clock[0]: offset relative to the references (see RelativeToAbsoluteOffset), [1] drift, [2] camera latency.
  double clock[3] = {0, 0, 0};
  double gravity_magnitude = 9.81;
  PoseSpline spline;  // T_base_tool(t_robot), t_robot in s from robot_ref_ns
  BiasWalk gyro_walk, accel_walk;  // off (constant biases) unless imu_bias chose the random walk
  // Cameras 1, 2, ... (empty: one camera). Sized before a problem is built on the state (its blocks point here).
  std::vector<ExtraCamera> cams;

  // Knot k of a walk's bias (k = 0: gyro_bias / accel_bias).
  double* GyroKnot(int k) { return k == 0 ? gyro_bias : gyro_walk.rest[k - 1].data(); }
  double* AccelKnot(int k) { return k == 0 ? accel_bias : accel_walk.rest[k - 1].data(); }
  // The biases at PC solver time t (constant when the walk is off).
  Eigen::Vector3d GyroBiasAt(double t_pc) const;
  Eigen::Vector3d AccelBiasAt(double t_pc) const;

  // Solver time: robot events t = (stamp - robot_ref_ns) * 1e-9, PC events
  // t = (stamp - pc_ref_ns) * 1e-9. The clock model t_robot = t_pc + offset
  // then holds with offset_solver = offset - (robot_ref_ns - pc_ref_ns) * 1e-9.
  int64_t robot_ref_ns = 0;
  int64_t pc_ref_ns = 0;

  double RobotTime(int64_t stamp_ns) const { return static_cast<double>(stamp_ns - robot_ref_ns) * 1e-9; }
  double PcTime(int64_t stamp_ns) const { return static_cast<double>(stamp_ns - pc_ref_ns) * 1e-9; }
  // The clock of camera k's images: {clock[0], clock[1], camera k's latency} (camera 0: clock itself).
  std::array<double, 3> CameraClock(int k) const {
    return {clock[0], clock[1], k == 0 ? clock[2] : cams.at(k - 1).latency[0]};
  }
  double RefDifference() const { return static_cast<double>(robot_ref_ns - pc_ref_ns) * 1e-9; }
  double AbsoluteOffset() const { return clock[0] + RefDifference(); }
  void SetAbsoluteOffset(double offset) { clock[0] = offset - RefDifference(); }

  Pose T_tool_cam() const;     // slot 1 (T_base_cam when eye_to_hand)
  Pose T_base_target() const;  // slot 2 (T_tool_target when eye_to_hand)
  Pose T_cam_imu() const;      // slot 3 (T_target_imu when eye_to_hand)
  // The pose on the tool that carries the IMU: T_tool_cam, or T_tool_target when eye_to_hand; its blocks.
  Pose T_tool_mount() const { return eye_to_hand ? T_base_target() : T_tool_cam(); }
  double* q_mount() { return eye_to_hand ? q_base_target : q_tool_cam; }
  double* p_mount() { return eye_to_hand ? p_base_target : p_tool_cam; }
  const double* q_mount() const { return eye_to_hand ? q_base_target : q_tool_cam; }
  const double* p_mount() const { return eye_to_hand ? p_base_target : p_tool_cam; }
  // The result.yaml names of the three slots (T_tool_cam, T_base_target, T_cam_imu, or the eye-to-hand names).
  const char* SlotName(int slot) const;
  void SetPose(const Pose& T, double* q, double* p) const;
  Eigen::Vector3d GravityBase() const;
};

// Appends one named scalar / the six scalars (tx ty tz [m], rx ry rz [rad, rotation vector]) of a pose.
void AppendEstimate(std::vector<Estimate>* out, const std::string& name, double value, const char* unit);
void AppendPoseEstimates(std::vector<Estimate>* out, const std::string& prefix, const Pose& T);

// The DESIGN.md scalars of a state (values only; the solver adds sigmas).
std::vector<Estimate> StateEstimates(const CalibState& s, bool with_camera, bool with_imu, bool with_robot);

// A state from a result's estimates (any method): what the result lacks keeps
// its nominal value (identity M, zero biases and lever arm, a level base,
// zero drift and latency). Time references from the dataset; the trajectory
// is left empty (RefitTrajectory fits it).
CalibState StateFromResult(const Result& result, const Dataset& dataset);

// Interpolated robot pose (slerp) at solver robot time t; false outside the recording.
bool InterpolateRobot(const std::vector<RobotPose>& robot, const CalibState& s, double t, Pose* T);

}  // namespace rigcal
