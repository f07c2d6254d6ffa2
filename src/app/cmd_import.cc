// rigcal import FORMAT SRC --out DIR: other tools' calibration data as a rigcal dataset
// (formats and conventions in rigcal/import/import.h).
#include <cstdio>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/import/aprilgrid.h"
#include "rigcal/import/ethz.h"
#include "rigcal/import/moveit.h"
#include "rigcal/import/import.h"

namespace rigcal {

namespace {

// "9x6" -> (9, 6); InputError naming the option otherwise.
void ParseSize(const std::string& text, const std::string& option, int* a, int* b) {
  std::smatch m;
  static const std::regex re("^([0-9]+)[xX]([0-9]+)$");
  if (!std::regex_match(text, m, re) || std::stoi(m[1].str()) <= 0 || std::stoi(m[2].str()) <= 0)
    throw InputError("command line", option, "expected AxB with positive integers, got '" + text + "'");
  *a = std::stoi(m[1].str());
  *b = std::stoi(m[2].str());
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// The AprilGrid / AprilTag board of the command line (--aprilgrid or --apriltags COLSxROWS, --tag-size,
// --tag-spacing, --no-corner-squares, --kalibr-target) into o->board (type aprilgrid). What is missing is left 0 for
// MissingImportOptions to name; options that exclude each other, or disagree with the Kalibr file, go to *conflicts.
void AprilTargetOptions(const ArgParser& p, ImportOptions* o, std::vector<std::string>* conflicts) {
  const bool grid = p.Given("--aprilgrid"), tags = p.Given("--apriltags"), kalibr = p.Given("--kalibr-target");
  if (!grid && !tags && !kalibr) {
    for (const char* opt : {"--tag-size", "--tag-spacing"})
      if (p.Given(opt)) conflicts->push_back(std::string(opt) + " without --aprilgrid, --apriltags or --kalibr-target");
    if (p.Flag("--no-corner-squares"))
      conflicts->push_back("--no-corner-squares without --aprilgrid or --kalibr-target");
    return;
  }
  const std::string april = grid ? "--aprilgrid" : tags ? "--apriltags" : "--kalibr-target";
  if (p.Given("--chessboard")) conflicts->push_back("--chessboard and " + april + " (give one target)");
  if (p.Given("--charuco")) conflicts->push_back("--charuco and " + april + " (give one target)");
  if (grid && tags)
    conflicts->push_back("--aprilgrid and --apriltags (the grid with or without Kalibr's corner squares: give one)");
  const std::string kfile = kalibr ? p.Get("--kalibr-target") : "";
  AprilGridOptions a;
  a.tag_cols = a.tag_rows = 0;
  a.tag_size = a.tag_spacing = 0.0;
  if (kalibr) a = LoadKalibrAprilGrid(kfile);
  a.corner_squares = !tags && !p.Flag("--no-corner-squares");
  // An option given with --kalibr-target must agree with the file.
  auto disagree = [&](const std::string& opt, const std::string& given, const std::string& in_file) {
    conflicts->push_back(opt + " " + given + " and --kalibr-target " + kfile + " (" + in_file + ")");
  };
  if (grid || tags) {
    const std::string opt = grid ? "--aprilgrid" : "--apriltags";
    int c = 0, r = 0;
    ParseSize(p.Get(opt), opt, &c, &r);
    if (kalibr && (c != a.tag_cols || r != a.tag_rows))
      disagree(opt, p.Get(opt), "tagCols " + std::to_string(a.tag_cols) + ", tagRows " + std::to_string(a.tag_rows));
    a.tag_cols = c;
    a.tag_rows = r;
  }
  const std::pair<const char*, double AprilGridOptions::*> numbers[] = {{"--tag-size", &AprilGridOptions::tag_size},
                                                                          {"--tag-spacing", &AprilGridOptions::tag_spacing}};
  for (const auto& [opt, field] : numbers) {
    if (!p.Given(opt)) continue;
    const double v = p.GetDouble(opt);
    if (kalibr && v != a.*field)
      disagree(opt, p.Get(opt),
               std::string(field == &AprilGridOptions::tag_size ? "tagSize " : "tagSpacing ") + Number(a.*field));
    a.*field = v;
  }
  o->board.type = "aprilgrid";
  o->board.april = a;
}

}  // namespace

int RunImport(const Args& args) {
  ArgParser p("import", "FORMAT SRC",
              "Converts calibration data of other tools into a rigcal dataset (problem.yaml + CSV), validated before\n"
              "it is written. FORMAT:\n"
              "  bouguet  SRC = the Camera Calibration Toolbox's corners.csv (or its folder): clicked corners,\n"
              "           board mm -> m; stamps = image number N of ImageN * 1 s (PC clock)\n"
              "  images   SRC = a folder of images: chessboard corners detected (needs --chessboard, --square), or\n"
              "           ChArUco corners (--charuco SXxSY squares, --square, --marker, --dictionary), or the tag\n"
              "           corners of an AprilGrid (--aprilgrid COLSxROWS tags, --tag-size, --tag-spacing, or\n"
              "           --kalibr-target FILE) or of a plain AprilTag board (--apriltags COLSxROWS, --tag-size,\n"
              "           --tag-spacing): tag36h11, target points with Kalibr's ids 4 * tag + corner;\n"
              "           stamps = index in the sorted file list * 1 s (PC clock)\n"
              "  visp     SRC = ViSP's eye-in-hand folder (franka_image-N.png, franka_pose_rPe_N.yaml theta-u,\n"
              "           chessboard-data.txt); robot stations, stamps = N * 1 s on both clocks\n"
              "  ethz     SRC = ../shared/data/ethz_robot_arm: hinge poses -> robot poses, target_ir -> T_cam_target\n"
              "  euroc-april SRC = ../shared/data/euroc_imu_april (AprilGrid detections, imu0.csv, config.yaml):\n"
              "           target points (id = tag_id * 4 + corner_idx), camera + IMU, no robot; stamps as recorded\n"
              "           (PC clock); --camera cam0 (default), cam1 or cam0,cam1 (both); EuRoC's intrinsics of each in\n"
              "           problem.yaml (camera.nominal_intrinsics) and DIR/euroc_reference.yaml (with EuRoC's\n"
              "           T_imu_cam, for cam1 also the stereo T_cam0_cam1), printed\n"
              "  euroc    SRC = a EuRoC/ASL folder: mav0/imu0/data.csv, mav0/cam0/data.csv (+ data/ images, chessboard\n"
              "           detected as for images) or mav0/cam0/corners.csv (cached detections, used instead of\n"
              "           the images), optional mav0/robot0/data.csv (T_base_tool, robot clock), target.yaml\n"
              "           (Kalibr checkerboard) and rigcal.yaml; written by rigcal export-dataset --format euroc\n"
              "  vnl      SRC = mrcal's corners.vnl (or its folder), with --board COLSxROWS --spacing METERS (the\n"
              "           corner grid); rows in mrcal's row-major order = rigcal ids; '-' = not detected;\n"
              "           stamps = image index in file order * 1 s (PC clock); --size WxH if no image is found\n"
              "  moveit   SRC = MoveIt Calibration's pose samples (pose_samples.json or its folder): pairs of\n"
              "           eef_wrt_world (T_base_tool) and obj_wrt_sensor (T_cam_target) at stations, with --rig;\n"
              "           solve with configs/pose_pairs.yaml\n"
              "Detections are cached in DIR/cam0_corners.csv; skipped images and their reasons in DIR/import_log.yaml.",
              2, 2);
  p.AddOption("--out", "DIR", "", "output dataset folder (created; replaced only when the import succeeds); required");
  p.AddOption("--glob", "PATTERNS", "*.jpg,*.png,*.tif", "images: comma-separated file name patterns (* and ?)");
  p.AddOption("--chessboard", "COLSxROWS", "", "images: inner corners along target x and y, e.g. 9x6");
  p.AddOption("--square", "METERS", "", "images: chessboard square size, m");
  p.AddOption("--detector", "NAME", "classic",
              "classic (findChessboardCorners + cornerSubPix) or sb (findChessboardCornersSB)");
  p.AddOption("--model", "NAME", "pinhole-radtan", "camera model written into problem.yaml: pinhole-radtan | equidistant");
  p.AddOption("--size", "WxH", "", "bouguet, vnl: image size when no image is found beside corners.csv / the vnl file");
  p.AddOption("--name", "NAME", "", "dataset name (default: the source folder's name)");
  p.AddOption("--charuco", "SQUARESXxSQUARESY", "",
              "images: a ChArUco board of that many squares (OpenCV's squaresX x squaresY) instead of a chessboard");
  p.AddOption("--marker", "METERS", "", "images, --charuco: marker side, m");
  p.AddOption("--dictionary", "NAME", "DICT_4X4_50", "images, --charuco: OpenCV's predefined ArUco dictionary");
  p.AddOption("--aprilgrid", "COLSxROWS", "",
              "images: Kalibr's AprilGrid of that many tag36h11 tags along target x and y (tag 0 at the origin)");
  p.AddOption("--apriltags", "COLSxROWS", "",
              "images: a plain board of that many tag36h11 tags (no corner squares; geometry as --aprilgrid)");
  p.AddOption("--tag-size", "METERS", "", "images, --aprilgrid/--apriltags: tag side, black border edge to edge, m");
  p.AddOption("--tag-spacing", "RATIO", "", "images, --aprilgrid/--apriltags: gap between tags / tag size (Kalibr's tagSpacing)");
  p.AddFlag("--no-corner-squares", "images, --aprilgrid/--kalibr-target: the board has no squares between the tags");
  p.AddOption("--kalibr-target", "FILE", "",
              "images: Kalibr's target.yaml (target_type 'aprilgrid', tagCols, tagRows, tagSize, tagSpacing)");
  p.AddOption("--board", "COLSxROWS", "", "vnl: corners of mrcal's grid along x and y, e.g. 10x10");
  p.AddOption("--spacing", "METERS", "", "vnl: corner spacing, m");
  p.AddOption("--camera", "NAME", "cam0",
              "euroc-april: cam0 or cam1 (that camera's detections, intrinsics, T_BS), or cam0,cam1 for both\n"
              "(camera 0 and camera 1 of the dataset: a stereo rig, more_cameras: in problem.yaml);\n"
              "images: subfolders of SRC, one per camera (A,B: SRC/A is camera 0, SRC/B camera 1), images of one\n"
              "file name in several folders taken at one instant");
  p.AddOption("--rig", "NAME", "", "moveit: eye_to_hand (camera fixed, target on the tool) | eye_in_hand (camera on the tool)");
  p.AddOption("--camera-shift", "SECONDS", "0", "euroc-april, euroc: s added to every camera stamp (a test of the time offset)");
  p.AddFlag("--quiet", "no progress output");
  if (!p.Parse(args)) return p.exit_code();
  const std::string format = p.positional()[0];
  const std::string src = p.positional()[1];
  ImportOptions o;
  o.name = p.Get("--name");
  o.glob = p.Get("--glob");
  o.quiet = p.Flag("--quiet");
  o.model = p.Get("--model");
  if (o.model != "pinhole-radtan" && o.model != "equidistant")
    throw InputError("command line", "--model", "expected pinhole-radtan or equidistant, got '" + o.model + "'");
  o.board.detector = p.Get("--detector");
  if (o.board.detector != "classic" && o.board.detector != "sb")
    throw InputError("command line", "--detector", "expected classic or sb, got '" + o.board.detector + "'");
  if (p.Given("--chessboard")) ParseSize(p.Get("--chessboard"), "--chessboard", &o.board.cols, &o.board.rows);
  if (p.Given("--square")) o.board.square = p.GetDouble("--square");
  std::vector<std::string> conflicts;
  if (p.Given("--charuco")) {
    if (p.Given("--chessboard")) conflicts.push_back("--chessboard and --charuco (give one target)");
    int sx = 0, sy = 0;
    ParseSize(p.Get("--charuco"), "--charuco", &sx, &sy);
    o.board.type = "charuco";
    o.board.cols = sx - 1;  // inner corners
    o.board.rows = sy - 1;
    if (p.Given("--marker")) o.board.marker = p.GetDouble("--marker");
    o.board.dictionary = p.Get("--dictionary");
  }
  AprilTargetOptions(p, &o, &conflicts);
  if (p.Given("--board")) ParseSize(p.Get("--board"), "--board", &o.board.cols, &o.board.rows);
  if (p.Given("--spacing")) o.board.square = p.GetDouble("--spacing");
  o.camera_shift_s = p.GetDouble("--camera-shift");
  o.camera = p.Get("--camera");
  if (format == "images" && p.Given("--camera")) {  // A,B,...: one subfolder of SRC per camera
    std::string name;
    for (const char ch : o.camera + ",") {
      if (ch != ',') {
        name += ch;
        continue;
      }
      if (name.empty()) throw InputError("command line", "--camera", "an empty folder name in '" + o.camera + "'");
      o.camera_folders.push_back(name);
      name.clear();
    }
  }
  if (p.Given("--size")) ParseSize(p.Get("--size"), "--size", &o.width, &o.height);
  // Every missing required option and every contradiction in one message: the command's --out and the importer's own.
  RequireImportOptions(format, o,
                       p.Given("--out") ? std::vector<std::string>{}
                                        : std::vector<std::string>{"--out DIR (the dataset folder to write)"},
                       conflicts);
  ImportOutput imp;
  if (format == "bouguet") imp = ImportBouguet(src, o);
  else if (format == "images") imp = ImportImages(src, o);
  else if (format == "visp") imp = ImportVisp(src, o);
  else if (format == "euroc-april") imp = ImportEurocApril(src, o);
  else if (format == "euroc") imp = ImportEuroc(src, o);
  else if (format == "vnl") imp = ImportVnl(src, o);
  else if (format == "ethz") imp = ImportEthz(src, o);
  else if (format == "moveit") imp = ImportMoveit(src, o, p.Given("--rig") ? p.Get("--rig") : "");
  else
    throw InputError("command line", "FORMAT",
                     "unknown format '" + format + "' (bouguet, images, visp, ethz, euroc-april, euroc, vnl, moveit)");
  WriteImport(imp, p.Get("--out"));
  if (!o.quiet) {
    int used = 0;
    for (const auto& e : imp.log) used += e.status == "used";
    std::printf("import %s: %d of %zu images with the target, %zu robot poses\n", format.c_str(), used, imp.log.size(),
                imp.dataset.robot.size());
    for (const auto& e : imp.log)
      if (e.status != "used") std::printf("  skipped %s: %s\n", e.file.c_str(), e.reason.c_str());
    for (const auto& n : imp.notes) std::printf("  note: %s\n", n.c_str());
    for (const auto& [name, text] : imp.extra_files)
      std::printf("wrote %s/%s:\n%s", p.Get("--out").c_str(), name.c_str(), text.c_str());
    std::printf("dataset: %s/problem.yaml (check it with rigcal validate)\n", p.Get("--out").c_str());
  }
  return kExitOk;
}

}  // namespace rigcal
