// The whole stepwise protocol: configuration (configs/stepwise.yaml) and the run that turns a
// dataset into a Result (method "stepwise", DESIGN.md names, sigma where a step gives one).
#pragma once

#include <string>

#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/stepwise/steps.h"

namespace rigcal {
namespace stepwise {

struct StepwiseOptions {
  TargetFromMarksOptions target;
  ZhangOptions camera;
  HandEyeOptions hand_eye;
  ImuAxesOptions imu_axes;
  LeverArmOptions lever_arm;
  ClockOptions clock;
};

// Strict parsing: every key optional (in-class defaults), unknown keys rejected (InputError with
// file, line and key). Layout documented in configs/stepwise.yaml.
StepwiseOptions ParseStepwiseOptions(const YamlMap& map);
StepwiseOptions LoadStepwiseOptions(const std::string& path);
// The effective configuration, as YAML (printed by the command, stored in the result).
YAML::Node StepwiseOptionsToYaml(const StepwiseOptions& options);

// Runs steps 1, 2, 6, 3, 4, 5 (steps.h says why 6 comes before 3) and fills the result:
//   camera.{fx..k3}; T_base_target.*; T_tool_cam.*; T_cam_imu.* (rotation R_tool_cam^T R_tool_imu,
//   translation = the lever arm); clock.offset; plus extra["stepwise"] with each step's diagnostics.
// Steps whose data are absent (no marks, no IMU) are skipped and reported as skipped.
Result RunStepwiseProtocol(const Dataset& dataset, const StepwiseOptions& options, bool quiet = false);

}  // namespace stepwise
}  // namespace rigcal
