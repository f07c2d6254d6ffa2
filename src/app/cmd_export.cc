// rigcal export result.yaml --format FORMAT --out FILE [--width W --height H] [--force] ...
// Formats and their conventions: include/rigcal/export/export.h.
#include <cstdio>
#include <string>

#include "commands.h"
#include "rigcal/core/error.h"
#include "rigcal/core/args.h"
#include "rigcal/export/export.h"

namespace rigcal {

int RunExport(const Args& args) {
  ArgParser p("export", "result.yaml",
              "Writes the calibration in result.yaml as a file another tool reads:\n"
              "  opencv  cv::FileStorage YAML (camera_matrix, distortion_coefficients k1 k2 p1 p2 k3, image size;\n          an equidistant lens: distortion_model fisheye, k1 k2 k3 k4 for cv::fisheye)\n"
              "  kalibr  camchain-imucam YAML (cam0: T_cam_imu maps IMU to camera, radtan [k1 k2 p1 p2],\n"
              "          timeshift_cam_imu = -clock.camera_latency so that t_imu = t_cam + shift) + imu0 block;\n          an equidistant lens as pinhole-equi [k1 k2 k3 k4]\n"
              "  ros     camera_info YAML (plumb_bob; equidistant for an equidistant lens)\n"
              "  mrcal   .cameramodel (LENSMODEL_OPENCV5; mrcal has no equidistant model: refused for it)\n"
              "  ros-tf  the camera's pose on the robot for tf2_ros static_transform_publisher: T_base_cam\n"
              "          (eye-to-hand, parent base_link) or T_tool_cam (eye-in-hand, parent tool0); m, quaternion\n"
              "  opencv-stereo  two cameras of a multi-camera result (camera 0 and --camera K, default 1):\n"
              "          camera_matrix_0/1, distortion_coefficients_0/1, R, T as cv::stereoCalibrate gives them\n"
              "          (p_camK = R p_cam0 + T, m), for cv::stereoRectify\n"
              "The opencv file also holds T_base_cam or T_tool_cam (4x4) when the result has it.\n"
              "Several cameras: --camera K exports camera K (opencv adds T_cam0_camK; mrcal's reference is camera 0;\n"
              "kalibr writes a camchain of every camera, camN with T_cn_cnm1, when the result has no IMU).\n"
              "The image size comes from the dataset named in result.yaml (dataset:) or from --width/--height.\n"
              "Kalibr has no k3: a k3 that moves image points by more than --k3-tolerance is refused unless --force.");
  p.AddOption("--format", "FORMAT", "", "opencv, kalibr, ros, mrcal, ros-tf or opencv-stereo", true);
  p.AddOption("--camera", "K", "auto", "several cameras: which camera (auto: 0; opencv-stereo: 1)");
  p.AddOption("--out", "FILE", "", "output file (written atomically; never over an input)", true);
  p.AddOption("--width", "PX", "0", "image width (0: from the dataset)");
  p.AddOption("--height", "PX", "0", "image height (0: from the dataset)");
  p.AddOption("--k3-tolerance", "PX", "0.01", "kalibr: largest image displacement (px) of dropping k3 accepted");
  p.AddFlag("--force", "kalibr: drop a k3 beyond --k3-tolerance instead of refusing");
  p.AddOption("--camera-name", "NAME", "cam0", "ros: camera_name");
  p.AddOption("--mrcal-reference", "FRAME", "cam", "mrcal: extrinsics rt_cam_ref with ref = cam (zeros), tool or imu");
  p.AddOption("--parent-frame", "NAME", "auto", "ros-tf: parent frame (auto: base_link eye-to-hand, tool0 eye-in-hand)");
  p.AddOption("--child-frame", "NAME", "auto", "ros-tf: child frame (auto: <camera-name>_optical_frame)");
  if (!p.Parse(args)) return p.exit_code();
  ExportOptions o;
  o.width = p.GetInt("--width");
  o.height = p.GetInt("--height");
  o.k3_tolerance_px = p.GetDouble("--k3-tolerance");
  o.force = p.Flag("--force");
  o.camera_name = p.Get("--camera-name");
  if (p.Get("--camera") != "auto") {
    o.camera = p.GetInt("--camera");
    if (o.camera < 0) throw InputError("command line", "option --camera", "must be >= 0, got " + p.Get("--camera"));
  }
  o.mrcal_reference = p.Get("--mrcal-reference");
  o.parent_frame = p.Get("--parent-frame") == "auto" ? "" : p.Get("--parent-frame");
  o.child_frame = p.Get("--child-frame") == "auto" ? "" : p.Get("--child-frame");
  const ExportFormat f = ParseExportFormat(p.Get("--format"));
  for (const auto& w : ExportResultFile(p.positional()[0], f, o, p.Get("--out")))
    std::fprintf(stderr, "rigcal export: warning: %s\n", w.c_str());
  std::printf("wrote %s (%s)\n", p.Get("--out").c_str(), ExportFormatName(f));
  return 0;
}

}  // namespace rigcal
