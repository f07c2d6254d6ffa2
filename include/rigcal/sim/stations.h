// Simulated robot stations with images (the station problem, configs/hand_eye.yaml), eye-in-hand or eye-to-hand:
// `rigcal simulate` of a configuration of format rigcal-sim-stations-1 (configs/sim/stations_*.yaml).
//
// Station i: a camera-from-target pose T_cam_target_i is drawn (the board's centre at (+-spread_x, +-spread_y,
// distance +- distance_spread) m in the camera, tilted up to `tilt` rad about x and y and 0.3 rad about the optical
// axis, uniform), and the robot pose that gives it:
//   eye_in_hand:  T_base_tool_i = T_base_target T_cam_target_i^-1 T_tool_cam^-1,
//   eye_to_hand:  T_base_tool_i = T_base_cam T_cam_target_i T_tool_target^-1.
// The image holds the checkerboard corners that project inside it, with Gaussian noise corner_px per axis; the
// robot reports T_base_tool_i with Gaussian noise robot_noise (rotation, left perturbation, rad per axis; position,
// m per axis). Image and robot pose of station i share the stamp 1.7e18 + i s on both clocks (robot.discrete:
// true). Ground truth: the intrinsics and the two poses under the names the solve writes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"
#include "rigcal/models/camera.h"
#include "rigcal/io/result.h"

namespace rigcal {

// A further camera of a stations simulation (more_cameras: entries): riding with camera 0 (eye_in_hand: a stereo
// head on the tool; eye_to_hand: a second camera fixed beside the first). Camera 0's corner noise.
struct StationSimCamera {
  LensModel lens = LensModel::kPinholeRadTan;
  int width = 1280, height = 960;  // px
  double intrinsics[9] = {800, 805, 640, 480, -0.2, 0.05, 1e-3, -5e-4, 0.0};
  Pose T_cam0_cam;                 // p_cam0 = T_cam0_cam p_camk
};

struct StationSimConfig {
  std::string file;
  std::string name = "stations";
  uint64_t seed = 1;
  HandEyeRig rig;  // problem.yaml rig: (eye_in_hand default) and the names of X, Z
  int stations = 20;
  int width = 1280, height = 960;          // px
  // camera.model: pinhole-radtan (fx fy cx cy k1 k2 p1 p2 k3) or equidistant (fx fy cx cy k1 k2 k3 k4).
  LensModel lens = LensModel::kPinholeRadTan;
  double intrinsics[9] = {800, 805, 640, 480, -0.2, 0.05, 1e-3, -5e-4, 0.0};
  double corner_px = 0.3;                  // px per axis
  int cols = 10, rows = 8;                 // inner corners
  double square = 0.04;                    // m
  // target.warp: [w_x, w_y] (m), the board bent as mrcal's calobject_warp: corner (c, r) moves along the target's
  // z by w_x (1 - x_r^2) + w_y (1 - y_r^2), x_r = 2 c / (cols - 1) - 1, y_r = 2 r / (rows - 1) - 1; written to the
  // truth as target.warp_x, target.warp_y when the key is given.
  bool has_warp = false;
  double warp[2] = {0.0, 0.0};
  Pose X;  // T_tool_cam (eye_in_hand) or T_base_cam (eye_to_hand)
  Pose Z;  // T_base_target (eye_in_hand) or T_tool_target (eye_to_hand)
  double robot_rotation_rad = 0.0, robot_position_m = 0.0;  // noise of the reported robot poses
  double distance = 0.8, distance_spread = 0.2, spread_x = 0.15, spread_y = 0.1, tilt = 0.5;  // m, m, m, m, rad
  std::vector<StationSimCamera> more_cameras;  // cameras 1, 2, ... (problem.yaml more_cameras:)
  bool quiet = false;
};

// True when the file's `format:` is rigcal-sim-stations-1.
bool IsStationSimConfig(const std::string& path);
// Strict reader (InputError with file, line and key; unknown keys rejected).
StationSimConfig LoadStationSimConfig(const std::string& path);

struct StationSimOutput {
  Dataset dataset;
  std::vector<TruthValue> truth;
};
StationSimOutput SimulateStations(const StationSimConfig& c);

}  // namespace rigcal
