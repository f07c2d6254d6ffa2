// Importers: other tools' calibration data to the rigcal dataset (problems/README.md).
//
//  bouguet: the Camera Calibration Toolbox's clicked corners as text (corners.csv: image, point index,
//    board X Y Z in mm, u v in px, (0,0) = centre of the upper-left pixel). Board points mm -> m. When the
//    points form a regular grid (13x12 at 30 mm in calib_example) the target is a checkerboard and
//    point k maps to the corner id row * cols + col at (col * square, row * square, 0); otherwise
//    type points with target_points.csv. Stamps: the image number N of "ImageN.*" times 1 s (PC clock).
//  images: a folder of images; chessboard corners by cv::findChessboardCorners + cv::cornerSubPix
//    (or cv::findChessboardCornersSB); image k of the sorted file list is stamped k * 1 s (PC clock).
//  visp: ViSP's eye-in-hand data (franka_image-N.png, franka_pose_rPe_N.yaml as [t (m), theta-u (rad)] of
//    T_base_tool, chessboard-data.txt); the station index N is the stamp, N * 1 s, on both clocks;
//    robot.discrete: true.
// Detections are the dataset's cam0_corners.csv (images are read once); an image without a target is listed
// with the reason in import_log.yaml, not fatal.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rigcal/io/dataset.h"

namespace rigcal {

struct ChessboardOptions {
  int cols = 0;                      // inner corners along target x
  int rows = 0;                      // inner corners along target y
  double square = 0.0;               // m
  std::string detector = "classic";  // classic (findChessboardCorners + cornerSubPix) | sb (findChessboardCornersSB)
};

struct ChessboardDetection {
  bool found = false;
  std::string reason;                    // why not found
  int width = 0, height = 0;             // px, of the image
  std::vector<Eigen::Vector2d> corners;  // id = row * cols + col order, px, (0,0) = centre of upper-left pixel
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
  std::string format;               // bouguet, images, visp
  std::string source;
};

struct ImportOptions {
  std::string name;                          // dataset name ("" = from the source folder)
  std::string glob = "*.jpg,*.png,*.tif";    // images: comma-separated patterns (* and ?)
  ChessboardOptions board;                   // images (visp: detector only; the board from chessboard-data.txt)
  std::string model = "pinhole-radtan";      // camera model written into problem.yaml
  int width = 0, height = 0;                 // bouguet: image size when no image can be read
  bool quiet = false;
};

ImportOutput ImportBouguet(const std::string& src, const ImportOptions& o);
ImportOutput ImportImages(const std::string& src, const ImportOptions& o);
ImportOutput ImportVisp(const std::string& src, const ImportOptions& o);

// Writes the dataset (WriteDataset) and import_log.yaml into an OutputDir at out_dir, validates it with
// LoadDataset in the staging folder, then commits (nothing is written on failure).
void WriteImport(const ImportOutput& imp, const std::string& out_dir);

// Case-sensitive match of a file name against one pattern with * and ?.
bool GlobMatch(const std::string& pattern, const std::string& name);

}  // namespace rigcal
