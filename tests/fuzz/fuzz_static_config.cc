// The static problems' configuration (configs/camera_only.yaml, configs/hand_eye.yaml; LoadStaticConfig): the input is the configuration file.
#include "fuzz_util.h"
#include "rigcal/solver/static_problems.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("static_config.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] { rigcal::LoadStaticConfig(path); });
  return 0;
}
