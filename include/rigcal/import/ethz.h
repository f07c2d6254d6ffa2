// ethz: the ETH robot-arm recording of ethz-asl/hand_eye_calibration (../shared/data/ethz_robot_arm, its
// README.md) as a pose-only dataset (configs/pose_only.yaml):
//   *_base_link_sr300_hinge.csv  -> robot_poses.csv (T_base_tool: the camera hinge in the robot base; robot clock)
//   *_target_ir.csv              -> cam0_target_poses.csv (T_cam_target; PC clock)
// Source files: CSV without a header, t [s], x, y, z [m], qx, qy, qz, qw (Hamilton, unit).
// Stamps: the decimal seconds are converted to int64 ns from their digits (exact; digits beyond the ninth
// decimal rounded half up), never through a double.
// Direction of the target poses: the file's poses are T_target_cam (the camera in the target frame), checked
// against the data: solved as T_cam_target (inverted on import) they give a constant T_base_target with residuals
// of about 1 deg / 5 mm RMS, taken as given (not inverted) about 20 deg / 340 mm (tests/pose_only). So the
// importer inverts them (target_from_camera = true); false writes them as given, for that check.
// The dataset has no target section (no corners) and the robot noise figures of NoiseSpec (spline-fit weights).
#pragma once

#include <string>

#include "rigcal/import/import.h"

namespace rigcal {

// "1487321563.1803279" -> 1487321563180327900 ns; InputError(file, line) on anything but [-]digits[.digits].
int64_t DecimalSecondsToNs(const std::string& text, const std::string& file, int line);

ImportOutput ImportEthz(const std::string& src, const ImportOptions& o, bool target_from_camera = true);

}  // namespace rigcal
