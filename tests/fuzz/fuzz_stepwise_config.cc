// The stepwise protocol's configuration (configs/stepwise.yaml; LoadStepwiseOptions): the input is the configuration file.
#include "fuzz_util.h"
#include "rigcal/stepwise/stepwise.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("stepwise_config.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] { rigcal::stepwise::LoadStepwiseOptions(path); });
  return 0;
}
