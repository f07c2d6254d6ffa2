// The Camera Calibration Toolbox's corners as text (ImportBouguet, `import bouguet SRC --size 640x480`).
#include "fuzz_util.h"
#include "rigcal/import/import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("bouguet/corners.csv");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::ImportOptions o;
  o.width = 640;
  o.height = 480;
  o.quiet = true;
  rigcal::fuzz::InputErrorOnly([&] { rigcal::ImportBouguet(path, o); });
  return 0;
}
