// mrcal's corners.vnl (ImportVnl, `import vnl --board 3x2 --spacing 0.1 --size 640x480`).
#include "fuzz_util.h"
#include "rigcal/import/import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("vnl/corners.vnl");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::ImportOptions o;
  o.board.cols = 3;
  o.board.rows = 2;
  o.board.square = 0.1;
  o.width = 640;
  o.height = 480;
  o.quiet = true;
  rigcal::fuzz::InputErrorOnly([&] { rigcal::ImportVnl(path, o); });
  return 0;
}
