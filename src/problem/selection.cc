#include "rigcal/problem/selection.h"

#include <algorithm>

namespace rigcal {

std::vector<BlockSelection::Entry> BlockSelection::Entries() {
  return {{"camera.intrinsics", 9, &intrinsics},
          {"T_tool_cam.rotation", 3, &tool_cam_rotation},
          {"T_tool_cam.translation", 3, &tool_cam_translation},
          {"T_base_target.rotation", 3, &base_target_rotation},
          {"T_base_target.translation", 3, &base_target_translation},
          {"T_cam_imu.rotation", 3, &cam_imu_rotation},
          {"T_cam_imu.translation", 3, &cam_imu_translation},
          {"imu.accel.M", 6, &accel_M},
          {"imu.accel.bias", 3, &accel_bias},
          {"imu.gyro.M", 9, &gyro_M},
          {"imu.gyro.bias", 3, &gyro_bias},
          {"gravity", 2, &gravity},
          {"clock.offset", 1, &clock_offset},
          {"clock.drift", 1, &clock_drift},
          {"clock.camera_latency", 1, &clock_camera_latency}};
}

BlockChoice* BlockSelection::Find(const std::string& name) {
  for (const Entry& e : Entries())
    if (name == e.name) return e.choice;
  return nullptr;
}

const BlockChoice* BlockSelection::Find(const std::string& name) const {
  return const_cast<BlockSelection*>(this)->Find(name);
}

bool BlockSelection::IntrinsicFixed(const std::string& entry) const {
  return std::find(fixed_intrinsics.begin(), fixed_intrinsics.end(), entry) != fixed_intrinsics.end();
}

}  // namespace rigcal
