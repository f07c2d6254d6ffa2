// rigcal export result.yaml --format FORMAT --out FILE [--width W --height H] [--force] ...
// Formats and their conventions: include/rigcal/export/export.h.
#include <cstdio>
#include <string>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/export/export.h"

namespace rigcal {

int RunExport(const Args& args) {
  ArgParser p("export", "result.yaml",
              "Writes the calibration in result.yaml as a file another tool reads:\n"
              "  opencv  cv::FileStorage YAML (camera_matrix, distortion_coefficients k1 k2 p1 p2 k3, image size)\n"
              "  kalibr  camchain-imucam YAML (cam0: T_cam_imu maps IMU to camera, radtan [k1 k2 p1 p2],\n"
              "          timeshift_cam_imu = -clock.camera_latency so that t_imu = t_cam + shift) + imu0 block\n"
              "  ros     camera_info YAML (plumb_bob)\n"
              "  mrcal   .cameramodel (LENSMODEL_OPENCV5)\n"
              "The image size comes from the dataset named in result.yaml (dataset:) or from --width/--height.\n"
              "Kalibr has no k3: a k3 that moves image points by more than --k3-tolerance is refused unless --force.");
  p.AddOption("--format", "FORMAT", "", "opencv, kalibr, ros or mrcal", true);
  p.AddOption("--out", "FILE", "", "output file (written atomically; never over an input)", true);
  p.AddOption("--width", "PX", "0", "image width (0: from the dataset)");
  p.AddOption("--height", "PX", "0", "image height (0: from the dataset)");
  p.AddOption("--k3-tolerance", "PX", "0.01", "kalibr: largest image displacement (px) of dropping k3 accepted");
  p.AddFlag("--force", "kalibr: drop a k3 beyond --k3-tolerance instead of refusing");
  p.AddOption("--camera-name", "NAME", "cam0", "ros: camera_name");
  p.AddOption("--mrcal-reference", "FRAME", "cam", "mrcal: extrinsics rt_cam_ref with ref = cam (zeros), tool or imu");
  if (!p.Parse(args)) return p.exit_code();
  ExportOptions o;
  o.width = p.GetInt("--width");
  o.height = p.GetInt("--height");
  o.k3_tolerance_px = p.GetDouble("--k3-tolerance");
  o.force = p.Flag("--force");
  o.camera_name = p.Get("--camera-name");
  o.mrcal_reference = p.Get("--mrcal-reference");
  const ExportFormat f = ParseExportFormat(p.Get("--format"));
  for (const auto& w : ExportResultFile(p.positional()[0], f, o, p.Get("--out")))
    std::fprintf(stderr, "rigcal export: warning: %s\n", w.c_str());
  std::printf("wrote %s (%s)\n", p.Get("--out").c_str(), ExportFormatName(f));
  return 0;
}

}  // namespace rigcal
