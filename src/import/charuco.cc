// ChArUco detection for the images importer (conventions in rigcal/import/import.h).
#include <algorithm>
#include <map>
#include <opencv2/imgproc.hpp>
#include <opencv2/core/version.hpp>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>

#include "import_util.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"

namespace rigcal {

namespace {

#if CV_VERSION_MAJOR == 4 && ((CV_VERSION_MINOR == 5 && CV_VERSION_REVISION >= 4) || CV_VERSION_MINOR == 6)
const cv::Point2f kInterpolationBias(0.5f, 0.5f);  // px
#elif CV_VERSION_MAJOR == 4 && CV_VERSION_MINOR < 5 || CV_VERSION_MAJOR == 4 && CV_VERSION_MINOR == 5
const cv::Point2f kInterpolationBias(0.0f, 0.0f);
#else
#error "ChArUco: check cv::aruco::interpolateCornersCharuco's 0.5 px bias for this OpenCV version (charuco.cc)"
#endif

// OpenCV's predefined dictionary by name (DICT_4X4_50 ... DICT_ARUCO_ORIGINAL).
cv::Ptr<cv::aruco::Dictionary> Dictionary(const std::string& name) {
  static const std::map<std::string, int> kNames = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},       {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},     {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},       {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},     {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},       {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},     {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},       {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},     {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  const auto it = kNames.find(name);
  if (it == kNames.end())
    throw InputError("command line", "--dictionary", "unknown ArUco dictionary '" + name + "' (e.g. DICT_4X4_50)");
  return cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(it->second));
}

}  // namespace

ChessboardDetection DetectCharuco(const cv::Mat& gray, const ChessboardOptions& o) {
  ChessboardDetection det;
  det.width = gray.cols;
  det.height = gray.rows;
  if (o.cols < 2 || o.rows < 2 || !(o.square > 0) || !(o.marker > 0) || !(o.marker < o.square))
    throw InputError("command line", "--charuco", "needs at least 3x3 squares, --square > --marker > 0");
  const cv::Ptr<cv::aruco::Dictionary> dict = Dictionary(o.dictionary);
  const cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      o.cols + 1, o.rows + 1, static_cast<float>(o.square), static_cast<float>(o.marker), dict);
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(gray, dict, marker_corners, marker_ids);
  if (marker_ids.empty()) {
    det.reason = "no ArUco marker of " + o.dictionary + " found";
    return det;
  }
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, board, corners, ids);
  if (ids.size() < 4) {
    det.reason = std::to_string(marker_ids.size()) + " markers but " + std::to_string(ids.size()) +
                 " ChArUco corners (at least 4 needed)";
    return det;
  }
  // OpenCV 4.5.4 to 4.6 (contrib aruco) shift the initial guesses by -0.5 px before cv::cornerSubPix and add
  // +0.5 px after it (opencv_contrib PR 3024), so every refined corner comes out 0.5 px right of and below the
  // saddle point in the pixel-centre convention (the bias removed in opencv PR 28380). Undone here; the test
  // checks a rendered, warped board within 0.1 px.
  // Its cv::cornerSubPix also stops at 0.1 px (DetectorParameters::cornerRefinementMinAccuracy), so the corners
  // are refined again here, 100 iterations or 1e-4 px, with a half window of 0.45 of the gap between a corner and
  // the nearest marker edge, (square - marker) / 2, in px (the square's size in px: the distance to the nearest
  // other corner), at least 2 px, at most 11 px.
  std::vector<cv::Point2f> refined(corners.size());
  for (size_t i = 0; i < corners.size(); ++i) refined[i] = corners[i] - kInterpolationBias;
  for (size_t i = 0; i < refined.size(); ++i) {
    double d = 1e9;
    for (size_t j = 0; j < refined.size(); ++j)
      if (j != i) d = std::min<double>(d, cv::norm(refined[j] - refined[i]));
    if (refined.size() < 2) break;
    const int half = std::clamp(static_cast<int>(0.45 * 0.5 * (1.0 - o.marker / o.square) * d), 2, 11);
    std::vector<cv::Point2f> one = {refined[i]};
    cv::cornerSubPix(gray, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    refined[i] = one[0];
  }
  for (size_t i = 0; i < ids.size(); ++i) {
    const cv::Point2f p = refined[i];
    if (!(p.x >= 0 && p.y >= 0 && p.x <= gray.cols - 1 && p.y <= gray.rows - 1)) continue;
    det.ids.push_back(ids[i]);
    det.corners.emplace_back(p.x, p.y);
  }
  det.found = det.ids.size() >= 4;
  if (!det.found) det.reason = "fewer than 4 ChArUco corners inside the image";
  return det;
}

ChessboardDetection DetectCharucoFile(const std::string& path, const ChessboardOptions& o) {
  return import_internal::DetectInImageFile(path, [&](const cv::Mat& gray) { return DetectCharuco(gray, o); });
}

}  // namespace rigcal
