// AprilGrid and AprilTag-board targets for the images importer.
//
// Geometry (Kalibr's AprilGrid, target.yaml: tagCols, tagRows, tagSize, tagSpacing): tag k sits at grid column
// c = k % cols and row r = k / cols; its black square (tagSize s edge to edge, the tag's black border included)
// spans x in [c (s + g), c (s + g) + s], y in [r (s + g), r (s + g) + s] on the target (z = 0), with the gap
// g = tagSpacing * s. Tag 0 is at the target origin; x runs along the columns, y along the rows (y points up
// on the printed sheet, as Kalibr prints it). Corner j of tag k, counter-clockwise from the tag's lower-left
// corner (j = 0: (x0, y0), 1: (x0 + s, y0), 2: (x0 + s, y0 + s), 3: (x0, y0 + s)), has the id 4 k + j, the
// numbering of Kalibr's detector, which ../shared/data/euroc_imu_april's detections follow.
//
// Kalibr's AprilGrid prints a black square of side g in every crossing of the gaps, touching the four tag
// corners around it; a plain AprilTag board (corner_squares: false) has none.
//
// Detection: cv::aruco::detectMarkers with OpenCV's DICT_APRILTAG_36h11 (the AprilTag library's tag36h11
// codes and ids), whose corner i (clockwise from the bitmap's top-left) is the tag corner 3 - i above, in up to
// four views (the image upscaled twice and the image itself, each with two adaptive-threshold constants: the
// grid's touching squares can merge a tag with its neighbours' blobs) until every tag is found. Each tag's
// corners are then refined on the image as the intersections of its four outer edges, each a line fitted to
// sub-pixel edge points along the middle 70 % of the side (the step of the grey profile across the edge, from
// its integral). Accuracy on rendered boards through homographies (tests/import/aprilgrid_test.cc): within
// 0.035 px on its poses while the code bits are at least 3.4 px, 0.13 px at 3 px; on the 8 pinhole views of
// tests/import/images_aprilgrid_test.cc (bits 3.4-4.6 px) up to 0.085 px. Tags whose id is outside the grid are
// ignored. Found with at least one tag (4 corners).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "rigcal/import/import.h"

namespace rigcal {

// AprilGridOptions (the grid: tags, tag size, spacing, corner squares) is declared in rigcal/import/import.h, for
// ChessboardOptions::april (the images importer's type aprilgrid).

// Kalibr's target.yaml of an AprilGrid (target_type: 'aprilgrid', tagCols, tagRows, tagSize, tagSpacing);
// InputError with the file and the key otherwise.
AprilGridOptions LoadKalibrAprilGrid(const std::string& target_yaml);

// The target points of the grid, id 4 k + j, in metres (z = 0).
struct AprilGridPoint {
  int id;
  Eigen::Vector3d point;
};
std::vector<AprilGridPoint> AprilGridPoints(const AprilGridOptions& o);

// Detects the grid's tags in a grey image; ids and corners (px, (0,0) = centre of the upper-left pixel) of
// the tags found, in the order of increasing id.
ChessboardDetection DetectAprilGrid(const cv::Mat& gray, const AprilGridOptions& o);
ChessboardDetection DetectAprilGridFile(const std::string& path, const AprilGridOptions& o);

}  // namespace rigcal
