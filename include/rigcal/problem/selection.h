// What every problem estimates, holds fixed or gives a prior, block by block (by name, never positional booleans).
// The joint, camera_imu, camera_only, hand_eye and pose_only problems read the same selection: each uses the
// blocks it has and ignores the others.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace rigcal {

enum class BlockMode { kEstimate, kFixed, kPrior };

// One parameter block's treatment. Values are in the block's natural layout: rotations as rotation vectors (rad),
// translations m, intrinsics as in models/camera.h, M and biases as in models/imu_model.h, gravity as the base tilt
// (rad, 2), clock entries s.
struct BlockChoice {
  BlockMode mode = BlockMode::kEstimate;
  std::optional<Eigen::VectorXd> nominal;     // start value (and value when fixed)
  std::optional<Eigen::VectorXd> prior_mean;  // for kPrior (defaults to nominal)
  std::optional<Eigen::VectorXd> prior_sigma;

  // The prior's mean: prior_mean, else nominal, else nullopt.
  std::optional<Eigen::VectorXd> PriorMean() const { return prior_mean ? prior_mean : nominal; }
};

// The selection's block names are the keys of `blocks:`, `nominal:` and `priors:` in the configurations.
struct BlockSelection {
  BlockChoice intrinsics;                     // camera.intrinsics (9)
  BlockChoice tool_cam_rotation;              // T_tool_cam.rotation (3)
  BlockChoice tool_cam_translation;           // T_tool_cam.translation (3)
  BlockChoice base_target_rotation;           // T_base_target.rotation (3)
  BlockChoice base_target_translation;        // T_base_target.translation (3)
  BlockChoice cam_imu_rotation;               // T_cam_imu.rotation (3)
  BlockChoice cam_imu_translation;            // T_cam_imu.translation (3): the lever arm
  BlockChoice accel_M;                        // imu.accel.M (6)
  BlockChoice accel_bias;                     // imu.accel.bias (3)
  BlockChoice gyro_M;                         // imu.gyro.M (9)
  BlockChoice gyro_bias;                      // imu.gyro.bias (3)
  BlockChoice gravity;                        // gravity (2: tilt of the base, rad)
  BlockChoice clock_offset;                   // clock.offset (1)
  BlockChoice clock_drift;                    // clock.drift (1)
  BlockChoice clock_camera_latency;           // clock.camera_latency (1)
  std::vector<std::string> fixed_intrinsics;  // entries of the intrinsics held at their start value (e.g. k3)

  // Every block by name with its value size (3 for a rotation vector), in the order above.
  struct Entry {
    const char* name;
    int size;
    BlockChoice* choice;
  };
  std::vector<Entry> Entries();
  // The block of that name; nullptr when there is none.
  BlockChoice* Find(const std::string& name);
  const BlockChoice* Find(const std::string& name) const;
  // True when the intrinsic `entry` (fx fy ... k4) is in fixed_intrinsics.
  bool IntrinsicFixed(const std::string& entry) const;
};

}  // namespace rigcal
