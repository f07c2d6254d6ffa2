// moveit: MoveIt Calibration's pose samples (the JSON its handeye_calibration_solver test reads, e.g.
// ../shared/data/moveit_eye_to_hand/pose_samples.json) as a pose-pair dataset (configs/pose_pairs.yaml).
// SRC = the file or its folder (pose_samples.json). The file is a JSON array of samples, each a pair
// [eef_wrt_world, obj_wrt_sensor] of 4 x 4 homogeneous matrices given row by row (translations in m):
//   eef_wrt_world  = T_base_tool   -> robot_poses.csv (station k stamped k * 1 s, robot clock, robot.discrete)
//   obj_wrt_sensor = T_cam_target  -> cam0_target_poses.csv (station k stamped k * 1 s, PC clock)
// The rig is not in the file (MoveIt's sensor mount type is a setting of its GUI): `--rig eye_to_hand | eye_in_hand`
// says it and is written into problem.yaml (`rig:`). Rotation blocks must be orthonormal within 1e-6 and the last
// row 0 0 0 1; InputError naming the file and the sample otherwise. No target section, no camera images.
#pragma once

#include <string>

#include "rigcal/import/import.h"

namespace rigcal {

ImportOutput ImportMoveit(const std::string& src, const ImportOptions& o, const std::string& rig);

}  // namespace rigcal
