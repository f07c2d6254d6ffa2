// rigcal export-dataset problem.yaml --format euroc --out DIR: a rigcal dataset in another tool's layout
// (layout and conventions in rigcal/import/import.h, WriteEurocFolder / ImportEuroc).
#include <cstdio>
#include <string>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset.h"

namespace rigcal {

int RunExportDataset(const Args& args) {
  ArgParser p("export-dataset", "problem.yaml",
              "Writes a rigcal dataset in another tool's folder layout (the inverse of rigcal import):\n"
              "  euroc  EuRoC/ASL: mav0/imu0/data.csv (#timestamp [ns],w_RS_S_x [rad s^-1],...), mav0/imu0/sensor.yaml\n"
              "         (noise densities), mav0/cam0/data.csv (#timestamp [ns],filename; no images are written),\n"
              "         mav0/cam0/corners.csv (the detections), mav0/cam0/sensor.yaml (resolution),\n"
              "         mav0/robot0/data.csv (T_base_tool as p_RS_R, q_RS w x y z; robot clock), target.yaml\n"
              "         (Kalibr checkerboard), rigcal.yaml (what the layout has no place for).\n"
              "Numbers %.17g: rigcal import euroc DIR gives back the same dataset.",
              1, 1);
  p.AddOption("--format", "FORMAT", "euroc", "euroc");
  p.AddOption("--out", "DIR", "", "output folder (created; replaced only when the export succeeds)", true);
  if (!p.Parse(args)) return p.exit_code();
  if (p.Get("--format") != "euroc")
    throw InputError("command line", "--format", "unknown format '" + p.Get("--format") + "' (euroc)");
  const Dataset d = LoadDataset(p.positional()[0]);
  std::vector<std::string> inputs = {p.positional()[0]};
  WriteEurocFolder(d, p.Get("--out"), inputs);
  std::printf("wrote %s (EuRoC/ASL layout: %zu images, %zu IMU samples, %zu robot poses)\n", p.Get("--out").c_str(),
              d.images.size(), d.imu.size(), d.robot.size());
  return kExitOk;
}

}  // namespace rigcal
