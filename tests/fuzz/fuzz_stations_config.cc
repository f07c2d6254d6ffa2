// The stations simulator's configuration (configs/sim/stations_*.yaml; LoadStationSimConfig, as simulate reads it):
// the input is the configuration file. A configuration the reader accepts and that is small (at most 30 stations,
// 400 target points, 3 further cameras) is also simulated: the simulator must not crash, hang or misbehave on any
// configuration the reader lets through.
#include "fuzz_util.h"
#include "rigcal/sim/stations.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("stations_config.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] {
    const rigcal::StationSimConfig c = rigcal::LoadStationSimConfig(path);
    if (c.stations <= 30 && c.cols * c.rows <= 400 && c.more_cameras.size() <= 3) rigcal::SimulateStations(c);
  });
  return 0;
}
