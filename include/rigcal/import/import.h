// Importers: other tools' calibration data to the rigcal dataset (problems/README.md).
//
//  bouguet: the Camera Calibration Toolbox's clicked corners as text (corners.csv: image, point index,
//    board X Y Z in mm, u v in px, (0,0) = centre of the upper-left pixel). Board points mm -> m. When the
//    points form a regular grid (13x12 at 30 mm in calib_example) the target is a checkerboard and
//    point k maps to the corner id row * cols + col at (col * square, row * square, 0); otherwise
//    type points with target_points.csv. Stamps: the image number N of "ImageN.*" times 1 s (PC clock).
//  images: a folder of images; chessboard corners by cv::findChessboardCorners + cv::cornerSubPix
//    (or cv::findChessboardCornersSB), ChArUco corners, or an AprilGrid / AprilTag board's tag corners
//    (rigcal/import/aprilgrid.h; target type points, id = 4 * tag + corner, target_points.csv); image k of the
//    sorted file list is stamped k * 1 s (PC clock). The image
//    size is the one most images with the target have; images of another size, unreadable ones and those
//    without the target are skipped (logged with the reason); none with the target is an InputError saying so.
//  visp: ViSP's eye-in-hand data (franka_image-N.png, franka_pose_rPe_N.yaml as [t (m), theta-u (rad)] of
//    T_base_tool, chessboard-data.txt); the station index N is the stamp, N * 1 s, on both clocks;
//    robot.discrete: true.
// Detections are the dataset's cam0_corners.csv (images are read once); an image without a target is listed
// with the reason in import_log.yaml, not fatal.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rigcal/io/dataset.h"

namespace rigcal {

// An AprilGrid or a plain AprilTag board (geometry, ids and detection in rigcal/import/aprilgrid.h).
struct AprilGridOptions {
  int tag_cols = 6;            // tags along target x
  int tag_rows = 6;            // tags along target y
  double tag_size = 0.088;     // m, the tag's black square edge to edge
  double tag_spacing = 0.3;    // gap between tags / tag_size (Kalibr's tagSpacing)
  bool corner_squares = true;  // Kalibr's AprilGrid (true) or a plain board of AprilTags (false)
  std::string family = "tag36h11";
};

struct ChessboardOptions {
  int cols = 0;                      // inner corners along target x
  int rows = 0;                      // inner corners along target y
  double square = 0.0;               // m
  std::string detector = "classic";  // classic (findChessboardCorners + cornerSubPix) | sb (findChessboardCornersSB)
  // ChArUco (OpenCV aruco): the board has (cols + 1) x (rows + 1) squares of `square` m; markers of `marker` m
  // from `dictionary` (an OpenCV predefined name, e.g. DICT_4X4_50).
  std::string type = "chessboard";   // chessboard | charuco | aprilgrid
  double marker = 0.0;               // m, ChArUco marker side
  std::string dictionary = "DICT_4X4_50";
  // aprilgrid: Kalibr's AprilGrid or (april.corner_squares false) a plain AprilTag board; cols, rows and square
  // are not used. The target is then type points (AprilGridPoints: id = 4 * tag + corner).
  AprilGridOptions april;
};

struct ChessboardDetection {
  bool found = false;
  std::string reason;                    // why not found
  int width = 0, height = 0;             // px, of the image
  std::vector<Eigen::Vector2d> corners;  // id = row * cols + col order, px, (0,0) = centre of upper-left pixel
  std::vector<int> ids;                  // ChArUco (partial boards): the id of each corner; empty: id = index
  // The square between corners 0, 1, cols, cols + 1 is darker than its neighbour along x: tells the two
  // orderings of a board whose cols + rows is odd apart (see ConsistentOrientation).
  bool first_square_dark = false;
};

// Reverses the corner order (a 180 deg turn of the target frame) of the detections whose first square's
// colour disagrees with the majority, so that every image uses the same target frame (needed when the target
// is fixed in the world, hand-eye). Only for cols + rows odd (otherwise the board looks the same turned).
// Returns the number of detections reversed.
int ConsistentOrientation(std::vector<ChessboardDetection*>& dets, int cols, int rows);

// Reads one image (grey) and detects the chessboard; an unreadable file is a reason, not an exception.
ChessboardDetection DetectChessboardFile(const std::string& path, const ChessboardOptions& o);

// ChArUco: cv::aruco::detectMarkers (default parameters) + cv::aruco::interpolateCornersCharuco (no camera
// model: local homographies + cornerSubPix) on a board made by cv::aruco::CharucoBoard::create(cols + 1,
// rows + 1, square, marker, dictionary). OpenCV's chessboard corner i = y * cols + x at ((x + 1) * square,
// (y + 1) * square) is rigcal's corner id i at (x * square, y * square, 0) (the target origin at corner 0).
// Found with at least 4 corners; otherwise the reason.
ChessboardDetection DetectCharuco(const cv::Mat& gray, const ChessboardOptions& o);
ChessboardDetection DetectCharucoFile(const std::string& path, const ChessboardOptions& o);

struct ImportLogEntry {
  std::string file;
  int64_t stamp_ns = 0;
  int corners = 0;
  std::string status;  // "used" or "skipped"
  std::string reason;
};

struct ImportOutput {
  Dataset dataset;
  std::vector<ImportLogEntry> log;
  std::vector<std::string> inputs;  // files read (protected from the output folder)
  std::string format;               // bouguet, images, visp, euroc-april, euroc, vnl
  std::string source;
  std::string stamps_note;          // how the stamps were made, for import_log.yaml ("" = the format's default)
  std::vector<std::string> notes;   // further facts for import_log.yaml (noise figures assumed, shifts applied)
  // Further files written beside problem.yaml: (file name, text).
  std::vector<std::pair<std::string, std::string>> extra_files;
};

struct ImportOptions {
  std::string name;                          // dataset name ("" = from the source folder)
  std::string glob = "*.jpg,*.png,*.tif";    // images: comma-separated patterns (* and ?)
  ChessboardOptions board;                   // images (visp: detector only; the board from chessboard-data.txt)
  std::string model = "pinhole-radtan";      // camera model written into problem.yaml
  int width = 0, height = 0;                 // bouguet: image size when no image can be read
  bool quiet = false;
  double camera_shift_s = 0.0;               // euroc-april, euroc: s added to every camera stamp
  std::string camera = "cam0";               // euroc-april: cam0, cam1, or both (cam0,cam1: camera 0, camera 1)
  // images: the cameras' subfolders of SRC (camera 0, 1, ...; `--camera A,B`); empty: SRC holds one camera's images.
  std::vector<std::string> camera_folders;
};

ImportOutput ImportBouguet(const std::string& src, const ImportOptions& o);
// images: SRC's image files (--glob), natural order, stamp k s for the k-th; the target detected in each. With
// o.camera_folders (A, B, ...): SRC/A is camera 0, SRC/B camera 1, ...; images of one file name in several folders
// are one instant (one stamp: k s for the k-th name of the union of the folders' names in natural order), each
// camera's image size its own; more_cameras: in problem.yaml, camK_corners.csv, import_log.yaml entries "B/name".
ImportOutput ImportImages(const std::string& src, const ImportOptions& o);
ImportOutput ImportVisp(const std::string& src, const ImportOptions& o);

// euroc-april: the folder ../shared/data/euroc_imu_april (its README.md), camera o.camera (cam0 or cam1; cam0
//   named below, cam1's files and keys alike): cam0_detections.csv
//   (ts_ns, tag_id, corner_idx, u_px, v_px, x_m, y_m, z_m), cam0_frames.csv (every frame's stamp), imu0.csv
//   (ts ns, w rad/s, a m/s^2), config.yaml (Kalibr/yac settings). Target type points: corner id =
//   tag_id * 4 + corner_idx at (x, y, z) m (every detection of an id must agree within 1e-9 m). Camera and IMU
//   stamps as given (PC clock), camera stamps + camera_shift_s. Camera pinhole-radtan with config.yaml's
//   cam0.resolution; noise from imu0.sigma_g_c, sigma_a_c, sigma_gw_c, sigma_aw_c; gravity from imu0.g;
//   corner_px 0.5 (config.yaml has no corner noise). No robot. Frames without detections are logged. Writes
//   euroc_reference.yaml beside problem.yaml: EuRoC's cam0 intrinsics as nominal camera.intrinsics
//   [fx, fy, cx, cy, k1, k2, p1, p2, 0] (also in problem.yaml as camera.nominal_intrinsics) and EuRoC's published
//   T_imu_cam0 (T_BS); for cam1 T_imu_cam1 and config.yaml's stereo T_cam0_cam1.
ImportOutput ImportEurocApril(const std::string& src, const ImportOptions& o);

// euroc: the EuRoC/ASL folder layout, SRC/mav0/...:
//   imu0/data.csv  "#timestamp [ns],w_RS_S_x [rad s^-1],...,a_RS_S_z [m s^-2]" (PC clock); imu0/sensor.yaml
//     (optional) gyroscope_noise_density, gyroscope_random_walk, accelerometer_noise_density, accelerometer_random_walk;
//   cam0/data.csv  "#timestamp [ns],filename" (PC clock), images in cam0/data/; cam0/sensor.yaml resolution
//     [w, h] and distortion_model (radial-tangential | equidistant); cam0/corners.csv (rigcal's cam0_corners.csv
//     format), when present, holds the detections and the images are not read (the cache);
//   robot0/data.csv (optional) "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],
//     q_RS_z []" = T_base_tool (R = base, S = tool), robot clock; same columns as EuRoC's vicon0/data.csv.
//   SRC/target.yaml: Kalibr's checkerboard target (targetCols, targetRows, rowSpacingMeters, colSpacingMeters)
//     or "target_type: points" with points_file (rigcal's target_points.csv); absent: --chessboard and --square.
//   SRC/rigcal.yaml (optional, written by WriteEurocFolder): name, gravity, camera model, corner_px, robot noise,
//     robot_discrete, calibration_marks, protocol, ground_truth (copied).
// Stamps as recorded; camera stamps + camera_shift_s.
ImportOutput ImportEuroc(const std::string& src, const ImportOptions& o);

// Writes `d` in the layout ImportEuroc reads (no images: the detections in mav0/cam0/corners.csv, data.csv names
// <stamp>.png), numbers %.17g, through an OutputDir (nothing written on failure; never over one of `inputs`).
// ImportEuroc of the folder gives back `d` (stamps and values exact).
void WriteEurocFolder(const Dataset& d, const std::string& out_dir, const std::vector<std::string>& inputs = {});

// vnl: mrcal's corners.vnl (SRC = the file or its folder), board o.board.cols x rows corners at o.board.square
//   (--board, --spacing): rows "filename x y [level]", per image COLS * ROWS rows in row-major order (x fastest) =
//   rigcal ids, or one "filename - -" row (no board); x, y or level '-' or < 0: corner not detected. Images with
//   3 or fewer valid corners are skipped (as mrcal does). Stamps: image k in file order * 1 s (PC clock). Image
//   size from the first readable listed image, else o.width x o.height (--size).
ImportOutput ImportVnl(const std::string& src, const ImportOptions& o);

// Detects the chessboard o.board in `files` (stamps given, PC clock) with progress, fills out->dataset.images,
// camera size (the first readable image's; other sizes skipped with the reason), model and out->log.
void DetectChessboardImages(const std::vector<std::string>& files, const std::vector<int64_t>& stamps,
                            const ImportOptions& o, ImportOutput* out);

// Writes the dataset (WriteDataset) and import_log.yaml into an OutputDir at out_dir, validates it with
// LoadDataset in the staging folder, then commits (nothing is written on failure).
void WriteImport(const ImportOutput& imp, const std::string& out_dir);

// The required options of importer `format` that `o` lacks (or holds invalid), each as "--name METAVAR (what)":
// images --chessboard and --square (ChArUco: --charuco, --square, --marker; AprilGrid / AprilTag board:
// --aprilgrid or --apriltags or --kalibr-target, --tag-size, --tag-spacing), vnl --board and --spacing.
std::vector<std::string> MissingImportOptions(const std::string& format, const ImportOptions& o);
// Throws ONE InputError ("command line") naming every missing option: `missing` (e.g. the command's own --out)
// and those of MissingImportOptions, and every contradiction in `conflicts` (options that exclude each other or
// disagree, found by the command). The importers call it themselves; a command calls it first to add its own.
void RequireImportOptions(const std::string& format, const ImportOptions& o, std::vector<std::string> missing = {},
                          const std::vector<std::string>& conflicts = {});

// Case-sensitive match of a file name against one pattern with * and ?.
bool GlobMatch(const std::string& pattern, const std::string& name);

}  // namespace rigcal
