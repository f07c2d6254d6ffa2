// The pose-only configuration (configs/pose_only.yaml; LoadPoseOnlyConfig): the input is the configuration file.
#include "fuzz_util.h"
#include "rigcal/solver/pose_only.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("pose_only_config.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] { rigcal::LoadPoseOnlyConfig(path); });
  return 0;
}
