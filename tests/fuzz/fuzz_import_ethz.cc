// The ETH robot-arm CSV files (ImportEthz): the first byte picks the hinge (robot) or the target file, the rest
// replaces it; the other is a small valid file.
#include "fuzz_util.h"
#include "rigcal/import/ethz.h"

namespace {

std::string PoseLines(double t0, double x) {
  std::string s;
  for (int i = 0; i < 5; ++i)
    s += std::to_string(t0 + 0.02 * i) + ", " + std::to_string(x + 0.001 * i) +
         ", 0.03, 0.89, 0.534764115264, -0.514214591398, -0.496530801764, -0.450630511528\n";
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rigcal::fuzz::Folder folder("ethz", {{"bag_base_link_sr300_hinge.csv", PoseLines(1487321563.68, 0.6)},
                                              {"bag_target_ir.csv", PoseLines(1487321563.18, 0.2)}});
  const size_t k = rigcal::fuzz::Select(&data, &size, folder.size());
  rigcal::ImportOptions o;
  o.quiet = true;
  folder.With(k, data, size, [&] { rigcal::ImportEthz(folder.dir(), o); });
  return 0;
}
