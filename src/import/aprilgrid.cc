// AprilGrid / AprilTag-board detection for the images importer (conventions in rigcal/import/aprilgrid.h).
#include "rigcal/import/aprilgrid.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "import_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"

namespace rigcal {

namespace {

void CheckOptions(const AprilGridOptions& o, const std::string& where) {
  if (o.tag_cols < 1 || o.tag_rows < 1 || !(o.tag_size > 0) || !(o.tag_spacing > 0) || !std::isfinite(o.tag_size) ||
      !std::isfinite(o.tag_spacing))
    throw InputError(where, "", "AprilGrid needs tagCols, tagRows >= 1 and tagSize, tagSpacing > 0");
  if (o.family != "tag36h11")
    throw InputError(where, "", "AprilTag family '" + o.family + "' is not supported (tag36h11 is)");
}

// The lower-left corner of tag k's black square on the target, m.
Eigen::Vector2d TagOrigin(const AprilGridOptions& o, int k) {
  const double pitch = o.tag_size * (1.0 + o.tag_spacing);
  return {(k % o.tag_cols) * pitch, (k / o.tag_cols) * pitch};
}

// Bilinear grey value at (x, y) px ((0,0) = centre of the upper-left pixel); false outside the image.
bool Sample(const cv::Mat& gray, double x, double y, double* v) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= gray.cols || y0 + 1 >= gray.rows) return false;
  const double fx = x - x0, fy = y - y0;
  const auto g = [&](int r, int c) { return static_cast<double>(gray.at<uchar>(r, c)); };
  *v =
      (1 - fy) * ((1 - fx) * g(y0, x0) + fx * g(y0, x0 + 1)) + fy * ((1 - fx) * g(y0 + 1, x0) + fx * g(y0 + 1, x0 + 1));
  return true;
}

struct Line {  // n . x = d, |n| = 1
  Eigen::Vector2d n;
  double d;
};

// Where the grey profile across an edge at c (unit normal n) steps between its dark and bright levels, as an
// offset along n: the profile over [-w, w] normalised to [0, 1] by its extremes, and for a rising profile the
// step at w - integral, for a falling one at -w + integral (exact for any symmetric blur of a step). Repeated
// with the window centred on the result, so that the window is symmetric about the edge. False when the
// profile leaves the image or has no contrast.
bool EdgeOffset(const cv::Mat& gray, const Eigen::Vector2d& c, const Eigen::Vector2d& n, double w, double* offset) {
  const double step = 0.1;
  const int half = static_cast<int>(w / step);
  double centre = 0.0;
  for (int iter = 0; iter < 3; ++iter) {
    std::vector<double> prof;
    for (int k = -half; k <= half; ++k) {
      double v;
      const Eigen::Vector2d q = c + n * (centre + k * step);
      if (!Sample(gray, q.x(), q.y(), &v)) return false;
      prof.push_back(v);
    }
    const auto [lo, hi] = std::minmax_element(prof.begin(), prof.end());
    if (*hi - *lo < 10.0) return false;
    double integral = 0;
    for (size_t k = 0; k + 1 < prof.size(); ++k)
      integral += 0.5 * step * ((prof[k] - *lo) + (prof[k + 1] - *lo)) / (*hi - *lo);
    const double span = 2 * half * step;
    const bool rising = prof.back() > prof.front();
    const double e = rising ? span - integral : integral;  // from the window's start
    const double next = centre - half * step + e;
    if (std::abs(next) > 2 * w) return false;
    centre = next;
  }
  *offset = centre;
  return true;
}

// The tag's outer edge from corner a to corner b, as a line fitted (total least squares) to edge points taken
// along the middle 70 % of the side (the ends are left out: there an AprilGrid's crossing squares touch the
// tag). False when fewer than 5 points were found.
bool FitEdge(const cv::Mat& gray, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double search, Line* line) {
  const Eigen::Vector2d dir = (b - a).normalized();
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  const double len = (b - a).norm();
  const int samples = std::max(5, static_cast<int>(len * 0.7));
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < samples; ++i) {
    const Eigen::Vector2d c = a + dir * len * (0.15 + 0.7 * (i + 0.5) / samples);
    double off;
    if (EdgeOffset(gray, c, normal, search, &off)) pts.push_back(c + normal * off);
  }
  if (pts.size() < 5) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) C += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  line->n = es.eigenvectors().col(0);
  line->d = line->n.dot(mean);
  return true;
}

// The four corners of a tag refined as the intersections of its four fitted edges (an edge of a quad stays a
// straight line through a homography, and a symmetric blur moves neither an edge nor an intersection of two; a
// corner refined by cv::cornerSubPix would be pulled inside an L corner). The profile across an edge reaches half
// a code bit either way (1/16 of the mean length of the two sides it runs between), at least 1 px. False when an edge
// cannot be fitted or a corner moves by more than that.
bool RefineTag(const cv::Mat& gray, std::vector<cv::Point2f>* corners) {
  Eigen::Vector2d c[4];
  for (int j = 0; j < 4; ++j) c[j] = Eigen::Vector2d((*corners)[j].x, (*corners)[j].y);
  Line edge[4];
  double search = 0;  // the largest edge's half bit, for the check below
  for (int j = 0; j < 4; ++j) {
    // Across edge j the code bits have the size of the neighbouring edges' bits (perspective); their mean.
    const double across = 0.5 * ((c[(j + 2) % 4] - c[(j + 1) % 4]).norm() + (c[j] - c[(j + 3) % 4]).norm());
    const double w = std::max(1.0, across / 16.0);
    search = std::max(search, w);
    if (!FitEdge(gray, c[j], c[(j + 1) % 4], w, &edge[j])) return false;
  }
  for (int j = 0; j < 4; ++j) {
    const Line& l1 = edge[(j + 3) % 4];  // the edge ending at corner j
    const Line& l2 = edge[j];            // the edge starting at it
    Eigen::Matrix2d A;
    A << l1.n.transpose(), l2.n.transpose();
    if (std::abs(A.determinant()) < 1e-6) return false;
    const Eigen::Vector2d p = A.inverse() * Eigen::Vector2d(l1.d, l2.d);
    if ((p - c[j]).norm() > search * 1.5) return false;
    (*corners)[j] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return true;
}

}  // namespace

AprilGridOptions LoadKalibrAprilGrid(const std::string& target_yaml) {
  const YamlMap y = YamlMap::LoadFile(target_yaml);
  const std::string type = y.GetString("target_type");
  if (type != "aprilgrid") y.Fail("target_type", "expected 'aprilgrid' (got '" + type + "')");
  AprilGridOptions o;
  o.tag_cols = y.GetInt("tagCols");
  o.tag_rows = y.GetInt("tagRows");
  o.tag_size = y.GetDouble("tagSize");
  o.tag_spacing = y.GetDouble("tagSpacing");
  if (o.tag_cols < 1) y.Fail("tagCols", "must be >= 1");
  if (o.tag_rows < 1) y.Fail("tagRows", "must be >= 1");
  if (!(o.tag_size > 0)) y.Fail("tagSize", "must be > 0 (m)");
  if (!(o.tag_spacing > 0)) y.Fail("tagSpacing", "must be > 0 (the gap / tagSize)");
  // Kalibr's optional id of the first tag; only 0 is supported.
  if (y.GetInt("codeOffset", 0) != 0) y.Fail("codeOffset", "only 0 is supported");
  y.Finish();
  return o;
}

std::vector<AprilGridPoint> AprilGridPoints(const AprilGridOptions& o) {
  CheckOptions(o, "AprilGrid options");
  std::vector<AprilGridPoint> pts;
  const double s = o.tag_size;
  const Eigen::Vector2d corner[4] = {{0, 0}, {s, 0}, {s, s}, {0, s}};
  for (int k = 0; k < o.tag_cols * o.tag_rows; ++k) {
    const Eigen::Vector2d c0 = TagOrigin(o, k);
    for (int j = 0; j < 4; ++j) {
      const Eigen::Vector2d p = c0 + corner[j];
      pts.push_back({4 * k + j, Eigen::Vector3d(p.x(), p.y(), 0.0)});
    }
  }
  return pts;
}

ChessboardDetection DetectAprilGrid(const cv::Mat& gray, const AprilGridOptions& o) {
  CheckOptions(o, "AprilGrid options");
  ChessboardDetection det;
  det.width = gray.cols;
  det.height = gray.rows;
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;  // refined below, to 1e-4 px
  // The AprilGrid's crossing squares touch the tags' corners, so in the thresholded image a tag and its four
  // squares can become one blob in which no quad is found. The tags are looked for in several views until every
  // tag of the grid is found: the image with OpenCV's default adaptive threshold constant (7), with 15 (the
  // mid-grey pixels where the corners touch then fall on the white side), and the image upscaled twice (the
  // touching corners come apart) with 15 and 25. On rendered grids (tests/import/aprilgrid_test.cc) the
  // upscaled views find every tag; the original ones find 11 to 36 of 36. Each view's quad of a tag is a
  // candidate, refined in the order of the views until one refines.
  cv::Mat up;
  cv::resize(gray, up, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
  const std::vector<std::tuple<const cv::Mat*, double, double>> views = {
      {&up, 15.0, 2.0}, {&up, 25.0, 2.0}, {&gray, 15.0, 1.0}, {&gray, 7.0, 1.0}};  // image, constant, scale
  const int num_tags = o.tag_cols * o.tag_rows;
  // Candidates by id, corners in the target's order (j = 3 - aruco's i).
  std::map<int, std::vector<std::vector<cv::Point2f>>> tags;
  int found_any = 0, outside = 0;
  for (const auto& [view, constant, scale] : views) {
    if (static_cast<int>(tags.size()) == num_tags) break;  // every tag has a candidate
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    params->adaptiveThreshConstant = constant;
    cv::aruco::detectMarkers(*view, dict, marker_corners, marker_ids, params);
    found_any += static_cast<int>(marker_ids.size());
    for (size_t m = 0; m < marker_ids.size(); ++m) {
      const int id = marker_ids[m];
      if (id < 0 || id >= num_tags) {
        ++outside;
        continue;
      }
      std::vector<cv::Point2f> c(4);
      // cv::resize's pixel centres: x_up = scale (x + 0.5) - 0.5.
      for (int i = 0; i < 4; ++i)
        c[3 - i] =
            (marker_corners[m][i] + cv::Point2f(0.5f, 0.5f)) / static_cast<float>(scale) - cv::Point2f(0.5f, 0.5f);
      tags[id].push_back(c);
    }
  }
  if (tags.empty()) {
    det.reason = found_any == 0 ? "no AprilTag (tag36h11) found"
                                : std::to_string(outside) + " AprilTags found, none with an id of the " +
                                      std::to_string(o.tag_cols) + "x" + std::to_string(o.tag_rows) + " grid";
    return det;
  }
  int unrefined = 0;
  for (auto& [id, candidates] : tags) {
    std::vector<cv::Point2f> c;
    for (auto& cand : candidates) {
      if (RefineTag(gray, &cand)) {
        c = cand;
        break;
      }
    }
    if (c.empty()) {
      ++unrefined;
      continue;
    }
    for (int j = 0; j < 4; ++j) {
      const cv::Point2f p = c[j];
      if (!(p.x >= 0 && p.y >= 0 && p.x <= gray.cols - 1 && p.y <= gray.rows - 1)) continue;
      det.ids.push_back(4 * id + j);
      det.corners.emplace_back(p.x, p.y);
    }
  }
  if (unrefined > 0 && det.ids.empty())
    det.reason = std::to_string(unrefined) + " AprilTags whose edges could not be fitted";
  det.found = det.ids.size() >= 4;
  if (!det.found) det.reason = "fewer than 4 AprilGrid corners inside the image";
  return det;
}

ChessboardDetection DetectAprilGridFile(const std::string& path, const AprilGridOptions& o) {
  return import_internal::DetectInImageFile(path, [&](const cv::Mat& gray) { return DetectAprilGrid(gray, o); });
}

}  // namespace rigcal
