// Chessboard detection for the importers (conventions in rigcal/import/import.h).
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "import_util.h"
#include "rigcal/import/import.h"

namespace rigcal {

namespace {

// classic: cv::findChessboardCorners (adaptive threshold, normalised image) then cv::cornerSubPix with a
// half window of 0.4 of the smallest corner spacing (at most 11 px, at least 2 px), 100 iterations or 1e-4 px.
// sb: cv::findChessboardCornersSB (sub-pixel by itself). Corners come row by row along target x, so the
// index is id = row * cols + col; coordinates use OpenCV's pixel-centre convention.
ChessboardDetection DetectChessboard(const cv::Mat& gray, const ChessboardOptions& o) {
  ChessboardDetection det;
  det.width = gray.cols;
  det.height = gray.rows;
  if (o.cols < 3 || o.rows < 3) {  // the callers check the board; OpenCV would throw a cv::Exception
    det.reason = "chessboard " + std::to_string(o.cols) + "x" + std::to_string(o.rows) + ": needs at least 3x3 inner corners";
    return det;
  }
  const cv::Size pattern(o.cols, o.rows);
  std::vector<cv::Point2f> c;
  bool found;
  if (o.detector == "sb") {
    found = cv::findChessboardCornersSB(gray, pattern, c, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
  } else {
    found = cv::findChessboardCorners(gray, pattern, c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  }
  if (!found || static_cast<int>(c.size()) != o.cols * o.rows) {
    det.reason = "chessboard " + std::to_string(o.cols) + "x" + std::to_string(o.rows) + " not found (" +
                 (o.detector == "sb" ? "findChessboardCornersSB" : "findChessboardCorners") + ")";
    return det;
  }
  if (o.detector != "sb") {
    double dmin = 1e9;
    for (int r = 0; r < o.rows; ++r)
      for (int k = 0; k + 1 < o.cols; ++k) dmin = std::min<double>(dmin, cv::norm(c[r * o.cols + k + 1] - c[r * o.cols + k]));
    const int half = std::max(2, std::min(11, static_cast<int>(0.4 * dmin)));
    cv::cornerSubPix(gray, c, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  }
  for (const auto& p : c) {
    if (!(p.x >= 0 && p.y >= 0 && p.x <= gray.cols - 1 && p.y <= gray.rows - 1)) {
      det.reason = "a refined corner lies outside the image";
      return det;
    }
    det.corners.emplace_back(p.x, p.y);
  }
  // Mean grey level at the centre of the first square and of its neighbour along x (5x5 px patches).
  auto level = [&](int a, int b, int cc, int d) {
    const cv::Point2f m = (c[a] + c[b] + c[cc] + c[d]) * 0.25f;
    const int x0 = std::clamp(static_cast<int>(std::lround(m.x)) - 2, 0, gray.cols - 5);
    const int y0 = std::clamp(static_cast<int>(std::lround(m.y)) - 2, 0, gray.rows - 5);
    return cv::mean(gray(cv::Rect(x0, y0, 5, 5)))[0];
  };
  const int n = o.cols;
  if (o.cols >= 3 && o.rows >= 2) det.first_square_dark = level(0, 1, n, n + 1) < level(1, 2, n + 1, n + 2);
  det.found = true;
  return det;
}

}  // namespace

ChessboardDetection DetectChessboardFile(const std::string& path, const ChessboardOptions& o) {
  return import_internal::DetectInImageFile(path, [&](const cv::Mat& gray) { return DetectChessboard(gray, o); });
}

int ConsistentOrientation(std::vector<ChessboardDetection*>& dets, int cols, int rows) {
  if ((cols + rows) % 2 == 0) return 0;
  int dark = 0, total = 0;
  for (const auto* d : dets)
    if (d->found) ++total, dark += d->first_square_dark ? 1 : 0;
  const bool want_dark = 2 * dark >= total;
  int reversed = 0;
  for (auto* d : dets) {
    if (!d->found || d->first_square_dark == want_dark) continue;
    std::reverse(d->corners.begin(), d->corners.end());
    d->first_square_dark = want_dark;
    ++reversed;
  }
  return reversed;
}

}  // namespace rigcal
