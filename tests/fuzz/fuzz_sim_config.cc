// The simulator's configuration (configs/sim/*.yaml; LoadSimConfig, as simulate and montecarlo read it): the input is the configuration file.
#include "fuzz_util.h"
#include "rigcal/sim/simulator.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("sim_config.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] { rigcal::LoadSimConfig(path); });
  return 0;
}
