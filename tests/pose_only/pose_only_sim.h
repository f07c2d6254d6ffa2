// A simulated pose-only dataset with known truth (tests only): a smooth 6-dof robot motion, robot poses at
// 50 Hz on the robot clock, camera-from-target poses at 30 Hz on the PC clock with a known clock offset
// (t_robot = t_pc + offset) and noise in the camera frame: R_meas = Exp(n_r) R_true, p_meas = p_true + n_p.
#pragma once

#include <cmath>
#include <random>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"

namespace rigcal {
namespace testing_pose {

struct SimTruth {
  Pose T_tool_cam = Pose::FromRotVec(Eigen::Vector3d(0.1, -0.2, 1.5), Eigen::Vector3d(0.03, -0.05, 0.10));
  Pose T_base_target = Pose::FromRotVec(Eigen::Vector3d(3.0, 0.1, 0.2), Eigen::Vector3d(0.8, 0.1, -0.3));
  double offset = 3.7;            // s, DESIGN.md clock.offset
  double rot_sigma = 2e-3;        // rad per axis
  double pos_sigma = 2e-3;        // m per axis
  double duration = 30.0;         // s of robot motion
  // Eye-to-hand (rig: eye_to_hand): the camera fixed in the base looking at the workspace, the target on the tool;
  // T_cam_target = T_base_cam^-1 T_base_tool T_tool_target.
  bool eye_to_hand = false;
  Pose T_base_cam = Pose::FromRotVec(Eigen::Vector3d(-2.0, 0.1, 0.2), Eigen::Vector3d(0.6, -0.9, 0.9));
  Pose T_tool_target = Pose::FromRotVec(Eigen::Vector3d(0.1, 0.05, -0.4), Eigen::Vector3d(0.02, -0.01, 0.08));
};

// T_base_tool at robot time t (s from the robot's first pose): sines of incommensurate frequencies.
inline Pose SimToolPose(double t) {
  const Eigen::Vector3d rv(0.35 * std::sin(2 * M_PI * 0.21 * t), 0.3 * std::sin(2 * M_PI * 0.33 * t + 1.0),
                           0.4 * std::sin(2 * M_PI * 0.17 * t + 2.0));
  const Eigen::Vector3d p(0.6 + 0.1 * std::sin(2 * M_PI * 0.13 * t), 0.1 * std::sin(2 * M_PI * 0.19 * t + 0.5),
                          0.5 + 0.08 * std::sin(2 * M_PI * 0.27 * t + 1.5));
  return Pose(ExpQ(rv) * ExpQ(Eigen::Vector3d(M_PI, 0, 0)), p);
}

inline Dataset MakeSimDataset(const SimTruth& truth, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Dataset d;
  d.name = "pose_only_sim";
  d.dir = ".";
  d.target.type = "";
  // Both clocks on epoch stamps (ns), the robot's ahead by the offset: t_robot = t_pc + offset.
  const int64_t offset_ns = static_cast<int64_t>(std::llround(truth.offset * 1e9));
  const int64_t robot0 = 1700000000000000000LL + offset_ns;  // robot clock at its first pose
  for (int k = 0; k <= static_cast<int>(truth.duration * 50); ++k) {
    const int64_t rel = static_cast<int64_t>(k) * 20000000LL;
    d.robot.push_back(RobotPose{robot0 + rel, SimToolPose(rel * 1e-9)});
  }
  // Camera frames at 30 Hz whose robot time lies in [0, duration] s from the robot's first pose.
  for (int k = 0;; ++k) {
    const int64_t rel = 33333333LL * k + 10000000LL;  // robot time of the frame, ns from robot0
    if (rel * 1e-9 > truth.duration) break;
    const int64_t pc_ns = robot0 + rel - offset_ns;
    const double t_robot = rel * 1e-9;
    const Pose T_ct = truth.eye_to_hand ? truth.T_base_cam.Inverse() * SimToolPose(t_robot) * truth.T_tool_target
                                        : (SimToolPose(t_robot) * truth.T_tool_cam).Inverse() * truth.T_base_target;
    const Eigen::Vector3d nr(n01(rng), n01(rng), n01(rng)), np(n01(rng), n01(rng), n01(rng));
    TargetPoseObs o;
    o.stamp_ns = pc_ns;
    o.T_cam_target = Pose(ExpQ(Eigen::Vector3d(truth.rot_sigma * nr)) * T_ct.q, T_ct.p + truth.pos_sigma * np);
    d.target_poses.push_back(o);
  }
  if (truth.eye_to_hand) d.rig = "eye_to_hand";
  d.noise.robot_position_m = 1e-5;
  d.noise.robot_rotation_rad = 1e-5;
  return d;
}

}  // namespace testing_pose
}  // namespace rigcal
