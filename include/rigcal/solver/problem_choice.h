// The problem a dataset calls for when `rigcal solve` is given no configuration: chosen from what the dataset
// holds, with the shipped configuration of that problem (configs/<file>).
//
//   robot (continuous) + camera + IMU          -> joint       (configs/joint.yaml)
//   camera + IMU, no robot                     -> camera_imu  (configs/camera_imu.yaml)
//   camera alone                               -> camera_only (configs/camera_only.yaml)
//   robot stations (robot.discrete) + images   -> hand_eye    (configs/hand_eye.yaml)
//   robot poses (continuous) + target poses    -> pose_only   (configs/pose_only.yaml)
//   robot stations + target poses              -> pose_pairs  (configs/pose_pairs.yaml)
// An eye-to-hand dataset (rig: eye_to_hand) by hand_eye, pose_only, pose_pairs or joint (the IMU on the tool with
// the target); camera-only or camera_imu contents are bad input there, with what the dataset holds in the message.
#pragma once

#include <string>

#include "rigcal/io/dataset.h"

namespace rigcal {

struct ProblemChoice {
  std::string problem;  // joint | camera_imu | camera_only | hand_eye | pose_only | pose_pairs
  std::string config;   // file name under configs/, e.g. "hand_eye.yaml"
  std::string holds;    // what the dataset holds, for the message ("robot stations + images")
};

// InputError naming the dataset when no problem fits its content.
ProblemChoice ChooseProblem(const Dataset& d);

}  // namespace rigcal
