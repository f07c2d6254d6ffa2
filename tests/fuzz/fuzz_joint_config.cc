// The joint solver's configuration (configs/joint.yaml, configs/camera_imu.yaml; LoadJointConfig): the input is the configuration file.
#include "fuzz_util.h"
#include "rigcal/solver/joint_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("joint_config.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] { rigcal::LoadJointConfig(path); });
  return 0;
}
