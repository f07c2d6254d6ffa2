// result.yaml as `compare` and `export` read it: ReadResult (what compare reads), then the four export formats
// (the image size given, no dataset); the same bytes are also read as a ground_truth.yaml (ReadTruth, compare
// --truth).
#include "fuzz_util.h"
#include "rigcal/export/export.h"
#include "rigcal/io/result.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = rigcal::fuzz::ScratchPath("result.yaml");
  rigcal::fuzz::WriteBytes(path, data, size);
  rigcal::fuzz::InputErrorOnly([&] {
    const rigcal::Result r = rigcal::ReadResult(path);
    rigcal::ExportOptions o;
    o.width = 640;
    o.height = 480;
    for (auto f : {rigcal::ExportFormat::kOpenCv, rigcal::ExportFormat::kKalibr, rigcal::ExportFormat::kRos,
                   rigcal::ExportFormat::kMrcal})
      rigcal::fuzz::InputErrorOnly([&] { rigcal::ExportResult(r, path, f, o, std::nullopt); });
  });
  rigcal::fuzz::InputErrorOnly([&] { rigcal::ReadTruth(path); });
  return 0;
}
