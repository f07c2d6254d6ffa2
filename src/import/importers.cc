// The importers (formats and conventions in rigcal/import/import.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "import_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/output.h"
#include "rigcal/core/progress.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/import/aprilgrid.h"
#include "rigcal/import/import.h"

namespace fs = std::filesystem;

namespace rigcal {

using import_internal::DefaultName;
using import_internal::DigitsAtMost;
using import_internal::IsRegularFile;
using import_internal::kSecond;
using import_internal::LineRef;
using import_internal::NewImport;
using import_internal::ParseNumber;
using import_internal::Split;
using import_internal::Trim;

namespace {

// Natural order: "Image2" before "Image10".
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      // The numbers compared as digit strings (any length; std::stoll threw for a long one): without their
      // leading zeros, the shorter is the smaller, else the first differing digit decides.
      std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size()));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size()));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = i2, j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void RequireFolder(const std::string& src) {
  if (!fs::is_directory(src)) throw InputError(src, "", "not a folder");
}

// A chessboard's or ChArUco board's inner corners (type checkerboard), or an AprilGrid's / AprilTag board's tag
// corners as type points (target_points.csv; AprilGridPoints lists ids 0 .. 4 N - 1 in order).
void FillTarget(Dataset* d, const ChessboardOptions& b) {
  if (b.type == "aprilgrid") {
    d->target.type = "points";
    d->target.points_file = "target_points.csv";
    d->target.points.clear();
    for (const AprilGridPoint& p : AprilGridPoints(b.april)) {
      if (p.id != static_cast<int>(d->target.points.size())) throw std::logic_error("AprilGrid ids not 0..N-1 in order");
      d->target.points.push_back(p.point);
    }
    return;
  }
  d->target.type = "checkerboard";
  d->target.cols = b.cols;
  d->target.rows = b.rows;
  d->target.square = b.square;
  MakeCheckerboardPoints(&d->target);
}

// The text of the first <tag>...</tag> in `xml`, trimmed; nullopt when absent.
std::optional<std::string> XmlValue(const std::string& xml, const std::string& tag) {
  const size_t a = xml.find("<" + tag + ">");
  if (a == std::string::npos) return std::nullopt;
  const size_t b = xml.find("</" + tag + ">", a);
  if (b == std::string::npos) return std::nullopt;
  const size_t begin = a + tag.size() + 2;
  return Trim(xml.substr(begin, b - begin));
}

// ViSP's camera file (vpXmlParserCamera: <camera> with image_width, image_height and a <model> of type
// perspectiveProjWithDistortion or perspectiveProjWithoutDistortion: px, py, u0, v0, kud): the first camera of
// the given size as nominal pinhole-radtan intrinsics, k1 = kud (ViSP's u = u0 + px x (1 + kud r^2) on the
// undistorted normalised point, OpenCV's k1), the other entries 0. nullopt (with a note) when no camera of that
// size is in the file; InputError when a value is missing or not a number.
std::optional<NominalIntrinsics> ReadVispCamera(const std::string& file, int width, int height,
                                                std::vector<std::string>* notes) {
  std::ifstream in(file);
  if (!in) throw InputError(file, "", "cannot open (ViSP's camera parameters)");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string xml = ss.str();
  auto number = [&](const std::string& block, const std::string& tag, bool required) {
    const auto v = XmlValue(block, tag);
    if (!v) {
      if (required) throw InputError(file, "<" + tag + ">", "missing in a <camera>");
      return 0.0;
    }
    char* end = nullptr;
    const double x = std::strtod(v->c_str(), &end);
    if (v->empty() || *end != '\0' || !std::isfinite(x))
      throw InputError(file, "<" + tag + ">", "not a finite number: '" + *v + "'");
    return x;
  };
  for (size_t pos = xml.find("<camera>"); pos != std::string::npos; pos = xml.find("<camera>", pos + 1)) {
    const size_t end = xml.find("</camera>", pos);
    if (end == std::string::npos) throw InputError(file, "<camera>", "not closed");
    const std::string cam = xml.substr(pos, end - pos);
    if (number(cam, "image_width", true) != width || number(cam, "image_height", true) != height) continue;
    const std::string type = XmlValue(cam, "type").value_or("");
    if (type != "perspectiveProjWithDistortion" && type != "perspectiveProjWithoutDistortion")
      throw InputError(file, "<type>", "expected perspectiveProjWithDistortion or perspectiveProjWithoutDistortion");
    NominalIntrinsics n;
    n.values[0] = number(cam, "px", true);
    n.values[1] = number(cam, "py", true);
    n.values[2] = number(cam, "u0", true);
    n.values[3] = number(cam, "v0", true);
    if (type == "perspectiveProjWithDistortion") n.values[4] = number(cam, "kud", true) + 0.0;  // ViSP writes -0
    if (!(n.values[0] > 0 && n.values[1] > 0)) throw InputError(file, "<px>", "px and py must be > 0");
    n.source = fs::path(file).filename().string() + ": ViSP's camera parameters (px, py, u0, v0; kud as k1)";
    return n;
  }
  notes->push_back(fs::path(file).filename().string() + " holds no camera of " + std::to_string(width) + "x" +
                   std::to_string(height) + " px: no nominal intrinsics");
  return std::nullopt;
}

// The dataset's image size: the size that most images with the target have (a tie: the earliest image's).
// False when no image has the target.
bool ChooseImageSize(const std::vector<ChessboardDetection>& dets, CameraSpec* cam) {
  std::map<std::pair<int, int>, int> count;
  for (const auto& det : dets)
    if (det.found) ++count[{det.width, det.height}];
  int best = 0;
  for (const auto& det : dets) {
    if (!det.found || count[{det.width, det.height}] <= best) continue;
    best = count[{det.width, det.height}];
    cam->width = det.width;
    cam->height = det.height;
  }
  return best > 0;
}

// The target as the messages name it, e.g. "6x6 AprilGrid (--aprilgrid COLSxROWS counts tags)".
std::string TargetName(const ChessboardOptions& board) {
  const auto size = [](int a, int b) { return std::to_string(a) + "x" + std::to_string(b); };
  if (board.type == "charuco") return "ChArUco board of " + size(board.cols + 1, board.rows + 1) + " squares (--charuco)";
  if (board.type == "aprilgrid")
    return size(board.april.tag_cols, board.april.tag_rows) +
           (board.april.corner_squares ? " AprilGrid (--aprilgrid COLSxROWS counts tags)"
                                       : " AprilTag board (--apriltags COLSxROWS counts tags)");
  return size(board.cols, board.rows) + " chessboard (--chessboard COLSxROWS counts inner corners)";
}

// Reads one image and detects the target of `board` in it; an unreadable file is a reason.
ChessboardDetection DetectTargetFile(const std::string& path, const ChessboardOptions& board) {
  if (board.type == "charuco") return DetectCharucoFile(path, board);
  if (board.type == "aprilgrid") return DetectAprilGridFile(path, board.april);
  return DetectChessboardFile(path, board);
}

// The error when no image shows the target: how many were unreadable and how many showed no target, with the
// first reason of each kind.
std::string NoTargetMessage(const std::vector<std::string>& files, const std::vector<ChessboardDetection>& dets,
                            const ChessboardOptions& board) {
  int unreadable = 0;
  std::string first_unreadable, first_without;
  for (size_t i = 0; i < dets.size(); ++i) {
    const std::string what = fs::path(files[i]).filename().string() + ": " + dets[i].reason;
    if (dets[i].width <= 0) {
      ++unreadable;
      if (first_unreadable.empty()) first_unreadable = what;
    } else if (first_without.empty()) {
      first_without = what;
    }
  }
  const int without = static_cast<int>(dets.size()) - unreadable;
  const std::string target = TargetName(board);
  const std::string n = std::to_string(dets.size());
  std::string m = without == 0 ? "no readable image: of " + n + " images, 0 readable"
                               : "the " + target + " was found in none of the " + n + " images: " +
                                     std::to_string(without) + " readable without the target";
  if (!first_without.empty()) m += " (first: " + first_without + ")";
  m += ", " + std::to_string(unreadable) + " unreadable";
  if (!first_unreadable.empty()) m += " (first: " + first_unreadable + ")";
  return m;
}

}  // namespace

// Detects the chessboard in `files` (stamps given), fills d->images and the log. The image size is the one most
// images with the target have; an image of another size, an unreadable one and one without the target are
// skipped, each with its reason in the log.
void DetectChessboardImages(const std::vector<std::string>& files, const std::vector<int64_t>& stamps,
                            const ImportOptions& o, ImportOutput* out) {
  Dataset& d = out->dataset;
  std::vector<ChessboardDetection> dets(files.size());
  const bool chessboard = o.board.type != "charuco" && o.board.type != "aprilgrid";
  std::string what = TargetName(o.board);  // "9x6 chessboard (--chessboard ...)" -> "9x6 chessboard"
  what = what.substr(0, what.find(" ("));
  Progress prog("detecting " + what, static_cast<long>(files.size()), o.quiet);
  for (size_t i = 0; i < files.size(); ++i) {
    ThrowIfInterrupted("detecting the target in " + files[i] + " (image " + std::to_string(i + 1) + ")");
    dets[i] = DetectTargetFile(files[i], o.board);
    prog.Update(static_cast<long>(i + 1));
  }
  prog.Done();
  if (!ChooseImageSize(dets, &d.camera)) throw InputError(out->source, "", NoTargetMessage(files, dets, o.board));
  for (auto& det : dets) {
    if (det.width <= 0 || (det.width == d.camera.width && det.height == d.camera.height))
      continue;
    const std::string size = "image size " + std::to_string(det.width) + "x" + std::to_string(det.height) +
                             " differs from the dataset's " + std::to_string(d.camera.width) + "x" +
                             std::to_string(d.camera.height) + " (the size of most images with the target)";
    det.reason = det.found ? size : det.reason + "; " + size;
    det.found = false;
  }
  std::vector<ChessboardDetection*> ptrs;
  for (auto& x : dets) ptrs.push_back(&x);
  // AprilTag ids fix the target frame; a ChArUco board's markers too.
  const int reversed = chessboard ? ConsistentOrientation(ptrs, o.board.cols, o.board.rows) : 0;
  (void)reversed;
  for (size_t i = 0; i < files.size(); ++i) {
    ImportLogEntry e;
    e.file = fs::path(files[i]).filename().string();
    e.stamp_ns = stamps[i];
    if (dets[i].found) {
      ImageObs im;
      im.stamp_ns = stamps[i];
      for (size_t k = 0; k < dets[i].corners.size(); ++k) {
        im.ids.push_back(dets[i].ids.empty() ? static_cast<int>(k) : dets[i].ids[k]);
        im.uv.push_back(dets[i].corners[k]);
      }
      d.images.push_back(im);
      e.status = "used";
      e.corners = static_cast<int>(im.ids.size());
    } else {
      e.status = "skipped";
      e.reason = dets[i].reason;
    }
    out->log.push_back(e);
    out->inputs.push_back(files[i]);
  }
  d.camera.model = o.model;
  d.camera.detections_file = "cam0_corners.csv";
}


bool GlobMatch(const std::string& pattern, const std::string& name) {
  // Iterative matcher with backtracking on the last '*'.
  size_t p = 0, n = 0, star = std::string::npos, mark = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p, ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = n;
    } else if (star != std::string::npos) {
      p = star + 1;
      n = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

// ---------------------------------------------------------------------------
// bouguet

namespace {

struct BouguetRow {
  std::string image;
  int point = 0;
  Eigen::Vector3d X;  // m
  Eigen::Vector2d uv;
  int line = 0;
};

// corners.csv: image,point,X_mm,Y_mm,Z_mm,u_px,v_px per line, an optional '#' header first; board mm -> m.
std::vector<BouguetRow> ReadBouguetRows(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file, "", "cannot open (the toolbox's corners as text: image,point,X_mm,Y_mm,Z_mm,u_px,v_px)");
  std::string line;
  int ln = 0;
  std::vector<BouguetRow> rows;
  while (std::getline(in, line)) {
    ++ln;
    const std::string t = Trim(line);
    if (t.empty()) continue;
    if (t[0] == '#') {
      if (ln != 1) throw InputError(file, LineRef(ln), "a header line is only allowed first");
      continue;
    }
    const auto f = Split(t, ',');
    if (f.size() != 7)
      throw InputError(file, LineRef(ln), "expected 7 fields (image,point,X_mm,Y_mm,Z_mm,u_px,v_px), got " +
                                              std::to_string(f.size()));
    BouguetRow r;
    r.image = Trim(f[0]);
    const double pt = ParseNumber(f[1], file, ln, "point");
    if (pt < 0 || pt != std::floor(pt) || pt > std::numeric_limits<int>::max())
      throw InputError(file, LineRef(ln), "point: not an index >= 0 (at most " +
                                              std::to_string(std::numeric_limits<int>::max()) + ")");
    r.point = static_cast<int>(pt);
    for (int k = 0; k < 3; ++k) r.X[k] = 1e-3 * ParseNumber(f[2 + k], file, ln, "board coordinate (mm)");
    for (int k = 0; k < 2; ++k) r.uv[k] = ParseNumber(f[5 + k], file, ln, "image coordinate (px)");
    r.line = ln;
    rows.push_back(r);
  }
  if (rows.empty()) throw InputError(file, "", "no corners");
  return rows;
}

// Board points: one position per point index, the same in every image; indices 0..N-1.
std::map<int, Eigen::Vector3d> BouguetBoard(const std::vector<BouguetRow>& rows, const std::string& file) {
  std::map<int, Eigen::Vector3d> board;
  for (const auto& r : rows) {
    auto it = board.find(r.point);
    if (it == board.end()) board[r.point] = r.X;
    else if ((it->second - r.X).norm() > 1e-9)
      throw InputError(file, LineRef(r.line),
                       "point " + std::to_string(r.point) + " has another board position than in an earlier image");
  }
  const int np = static_cast<int>(board.size());
  if (board.rbegin()->first != np - 1) throw InputError(file, "", "point indices are not 0..N-1");
  return board;
}

// The target: a checkerboard when the points form a regular grid x = col * s, y = row * s (any order of the
// indices), a point list otherwise. Returns the corner id of every point index.
std::vector<int> BouguetTarget(std::map<int, Eigen::Vector3d>& board, TargetSpec* target) {
  const int np = static_cast<int>(board.size());
  double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
  for (const auto& [k, X] : board) {
    xmin = std::min(xmin, X.x()), xmax = std::max(xmax, X.x());
    ymin = std::min(ymin, X.y()), ymax = std::max(ymax, X.y());
  }
  double s = 1e300;
  for (const auto& [k, X] : board)
    for (const auto& [k2, X2] : board)
      if (k2 > k) s = std::min(s, (X - X2).norm());
  // The grid's size in doubles: a spacing that is tiny against the extent (points almost on top of each
  // other) gives column and row counts far beyond int, whose product must not be formed in int.
  int cols = 0, rws = 0;
  bool grid = s > 0 && xmin == 0 && ymin == 0;
  if (grid) {
    const double nc = std::round((xmax - xmin) / s) + 1, nr = std::round((ymax - ymin) / s) + 1;
    grid = nc * nr == np;  // then both are at most np
    if (grid) cols = static_cast<int>(nc), rws = static_cast<int>(nr);
  }
  std::vector<int> id_of(np, -1);
  std::vector<bool> taken(static_cast<size_t>(np), false);
  for (const auto& [k, X] : board) {
    if (!grid) break;
    const double fc = X.x() / s, fr = X.y() / s;
    const long c = std::lround(fc), r = std::lround(fr);
    if (std::abs(fc - c) > 1e-6 || std::abs(fr - r) > 1e-6 || std::abs(X.z()) > 1e-12 || taken[r * cols + c]) {
      grid = false;
      break;
    }
    id_of[k] = static_cast<int>(r * cols + c);
    taken[id_of[k]] = true;
  }
  if (grid) {
    target->type = "checkerboard";
    target->cols = cols;
    target->rows = rws;
    target->square = s;
    MakeCheckerboardPoints(target);
  } else {
    target->type = "points";
    target->points_file = "target_points.csv";
    for (int k = 0; k < np; ++k) {
      id_of[k] = k;
      target->points.push_back(board[k]);
    }
  }
  return id_of;
}

// The images in the order of their number, stamp = number * 1 s, each logged as used. Returns the names.
std::vector<std::string> AddBouguetImages(const std::vector<BouguetRow>& rows, const std::vector<int>& id_of,
                                          const std::string& file, ImportOutput* out) {
  std::map<std::string, std::vector<const BouguetRow*>> per_image;
  for (const auto& r : rows) per_image[r.image].push_back(&r);
  std::vector<std::string> names;
  for (const auto& [n, v] : per_image) names.push_back(n);
  std::sort(names.begin(), names.end(), NaturalLess);
  static const std::regex number_re("([0-9]+)[^0-9]*$");
  int64_t last = INT64_MIN;
  for (const auto& n : names) {
    std::smatch m;
    if (!std::regex_search(n, m, number_re))
      throw InputError(file, LineRef(per_image[n].front()->line),
                       "image name '" + n + "' carries no number (stamps are the image number * 1 s)");
    const std::optional<int64_t> number = DigitsAtMost(m[1].str(), INT64_MAX / kSecond);
    if (!number)
      throw InputError(file, LineRef(per_image[n].front()->line),
                       "image name '" + n + "': the number is beyond " + std::to_string(INT64_MAX / kSecond) +
                           " (its stamp, number * 1 s in ns, would not fit in 64 bits)");
    const int64_t stamp = *number * kSecond;
    if (stamp == last)
      throw InputError(file, LineRef(per_image[n].front()->line), "two images with the number of '" + n + "'");
    last = stamp;
    ImageObs im;
    im.stamp_ns = stamp;
    std::vector<bool> seen(id_of.size(), false);
    for (const BouguetRow* r : per_image[n]) {
      if (seen[r->point])
        throw InputError(file, LineRef(r->line), "point " + std::to_string(r->point) + " twice in " + n);
      seen[r->point] = true;
      im.ids.push_back(id_of[r->point]);
      im.uv.push_back(r->uv);
    }
    out->dataset.images.push_back(im);
    ImportLogEntry e;
    e.file = n;
    e.stamp_ns = stamp;
    e.corners = static_cast<int>(im.ids.size());
    e.status = "used";
    out->log.push_back(e);
  }
  return names;
}

}  // namespace

ImportOutput ImportBouguet(const std::string& src, const ImportOptions& o) {
  ImportOutput out = NewImport("bouguet", src);
  const std::string dir = fs::is_directory(src) ? src : fs::path(src).parent_path().string();
  const std::string file = fs::is_directory(src) ? (fs::path(src) / "corners.csv").string() : src;
  const std::vector<BouguetRow> rows = ReadBouguetRows(file);
  out.inputs.push_back(file);
  std::map<int, Eigen::Vector3d> board = BouguetBoard(rows, file);
  Dataset& d = out.dataset;
  d.name = o.name.empty() ? DefaultName(src) : o.name;
  const std::vector<int> id_of = BouguetTarget(board, &d.target);
  const std::vector<std::string> names = AddBouguetImages(rows, id_of, file, &out);
  // Image size: from the first image that can be read, else the options.
  for (const auto& n : names) {
    const std::string path = (fs::path(dir) / n).string();
    if (!IsRegularFile(path)) continue;
    const cv::Mat im = ReadGrayImage(path);
    if (im.empty()) continue;
    d.camera.width = im.cols;
    d.camera.height = im.rows;
    break;
  }
  if (d.camera.width == 0) {
    d.camera.width = o.width;
    d.camera.height = o.height;
  }
  if (d.camera.width <= 0 || d.camera.height <= 0)
    throw InputError(file, "", "no image beside corners.csv to take the image size from: give --size WxH");
  d.camera.model = o.model;
  d.camera.detections_file = "cam0_corners.csv";
  return out;
}

std::vector<std::string> MissingImportOptions(const std::string& format, const ImportOptions& o) {
  std::vector<std::string> missing;
  const ChessboardOptions& b = o.board;
  if (format == "images" && b.type == "aprilgrid") {
    const char* grid = b.april.corner_squares ? "--aprilgrid COLSxROWS" : "--apriltags COLSxROWS";
    if (b.april.tag_cols < 1 || b.april.tag_rows < 1)
      missing.push_back(std::string(grid) + " (tags along target x and y, each >= 1; or --kalibr-target FILE)");
    if (!(b.april.tag_size > 0 && std::isfinite(b.april.tag_size)))
      missing.push_back("--tag-size METERS (the tag's black square edge to edge, > 0; or --kalibr-target FILE)");
    if (!(b.april.tag_spacing > 0 && std::isfinite(b.april.tag_spacing)))
      missing.push_back("--tag-spacing RATIO (the gap between tags / tag size, > 0; or --kalibr-target FILE)");
  } else if (format == "images" && b.type == "charuco") {
    if (b.cols < 2 || b.rows < 2) missing.push_back("--charuco SQUARESXxSQUARESY (squares, each >= 3)");
    if (!(b.square > 0)) missing.push_back("--square METERS (the square side, > 0)");
    if (!(b.marker > 0 && b.marker < b.square)) missing.push_back("--marker METERS (the marker side, 0 < marker < square)");
  } else if (format == "images") {
    // OpenCV's chessboard detectors need at least 3 inner corners each way (they throw a cv::Exception otherwise).
    if (b.cols < 3 || b.rows < 3) missing.push_back("--chessboard COLSxROWS (inner corners, each >= 3)");
    if (!(b.square > 0)) missing.push_back("--square METERS (the square size, > 0)");
  } else if (format == "vnl") {
    if (b.cols < 2 || b.rows < 2) missing.push_back("--board COLSxROWS (corners of mrcal's grid, each >= 2)");
    if (!(b.square > 0)) missing.push_back("--spacing METERS (the corner spacing, > 0)");
  }
  return missing;
}

void RequireImportOptions(const std::string& format, const ImportOptions& o, std::vector<std::string> missing,
                          const std::vector<std::string>& conflicts) {
  for (const auto& m : MissingImportOptions(format, o)) missing.push_back(m);
  if (missing.empty() && conflicts.empty()) return;
  std::string what;
  if (!missing.empty()) {
    what = std::string(missing.size() == 1 ? "this option is" : "these options are") + " required for " + format + ": ";
    for (size_t i = 0; i < missing.size(); ++i) what += (i ? "; " : "") + missing[i];
  }
  if (!conflicts.empty()) {
    what += std::string(what.empty() ? "" : "; and ") + "contradictory options for " + format + ": ";
    for (size_t i = 0; i < conflicts.size(); ++i) what += (i ? "; " : "") + conflicts[i];
  }
  throw InputError("command line", "", what);
}

// ---------------------------------------------------------------------------
// images

namespace {

// The file names of `dir` that match --glob, in natural order; InputError naming `dir` when none does.
std::vector<std::string> ImageNames(const std::string& dir, const ImportOptions& o) {
  std::vector<std::string> patterns;
  for (const auto& p : Split(o.glob, ',')) if (!Trim(p).empty()) patterns.push_back(Trim(p));
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string n = e.path().filename().string();
    for (const auto& p : patterns)
      if (GlobMatch(p, n)) {
        names.push_back(n);
        break;
      }
  }
  std::sort(names.begin(), names.end(), NaturalLess);
  if (names.empty()) throw InputError(dir, "", "no file matches --glob '" + o.glob + "'");
  return names;
}

// import images --camera A,B,...: each subfolder as one camera, paired by file name (ImportImages in import.h).
ImportOutput ImportImageFolders(const std::string& src, const ImportOptions& o) {
  ImportOutput out = NewImport("images", src);
  const std::vector<std::string>& cams = o.camera_folders;
  if (cams.size() > 16) throw InputError("command line", "--camera", "at most 16 cameras");
  std::vector<std::vector<std::string>> names(cams.size());
  std::vector<std::string> all;
  for (size_t k = 0; k < cams.size(); ++k) {
    for (size_t j = 0; j < k; ++j)
      if (cams[j] == cams[k]) throw InputError("command line", "--camera", "folder '" + cams[k] + "' given twice");
    const std::string dir = (fs::path(src) / cams[k]).string();
    RequireFolder(dir);
    names[k] = ImageNames(dir, o);
    all.insert(all.end(), names[k].begin(), names[k].end());
  }
  std::sort(all.begin(), all.end(), NaturalLess);
  all.erase(std::unique(all.begin(), all.end()), all.end());
  std::map<std::string, int64_t> stamp_of;
  for (size_t k = 0; k < all.size(); ++k) stamp_of[all[k]] = static_cast<int64_t>(k) * kSecond;
  out.dataset.name = o.name.empty() ? DefaultName(src) : o.name;
  FillTarget(&out.dataset, o.board);
  for (size_t k = 0; k < cams.size(); ++k) {
    ImportOutput one = NewImport("images", src);
    one.dataset.target = out.dataset.target;
    std::vector<std::string> files;
    std::vector<int64_t> stamps;
    for (const std::string& n : names[k]) {
      files.push_back((fs::path(src) / cams[k] / n).string());
      stamps.push_back(stamp_of.at(n));
    }
    if (!o.quiet) std::fprintf(stderr, "import images: camera %zu is %s (%zu images)\n", k, cams[k].c_str(), files.size());
    DetectChessboardImages(files, stamps, o, &one);
    for (ImportLogEntry& e : one.log) {
      e.file = cams[k] + "/" + e.file;
      out.log.push_back(e);
    }
    out.inputs.insert(out.inputs.end(), one.inputs.begin(), one.inputs.end());
    if (k == 0) {
      out.dataset.camera = one.dataset.camera;
      out.dataset.images = one.dataset.images;
    } else {
      CameraData cam;
      cam.spec = one.dataset.camera;
      cam.spec.detections_file = CornersFileName(static_cast<int>(k));
      cam.images = one.dataset.images;
      out.dataset.more_cameras.push_back(cam);
    }
  }
  std::string folders;
  for (size_t k = 0; k < cams.size(); ++k) folders += (k ? ", " : "") + std::string("camera ") + std::to_string(k) + " = " + cams[k];
  out.notes.push_back("cameras: " + folders + "; images with one file name in several folders are one instant");
  out.stamps_note = "k s for the k-th file name of the union of the cameras' folders (natural order)";
  return out;
}

}  // namespace

ImportOutput ImportImages(const std::string& src, const ImportOptions& o) {
  RequireFolder(src);
  RequireImportOptions("images", o);
  if (!o.camera_folders.empty()) return ImportImageFolders(src, o);
  ImportOutput out = NewImport("images", src);
  const std::vector<std::string> names = ImageNames(src, o);
  std::vector<std::string> files;
  std::vector<int64_t> stamps;
  for (size_t k = 0; k < names.size(); ++k) {
    files.push_back((fs::path(src) / names[k]).string());
    stamps.push_back(static_cast<int64_t>(k) * kSecond);
  }
  out.dataset.name = o.name.empty() ? DefaultName(src) : o.name;
  FillTarget(&out.dataset, o.board);
  DetectChessboardImages(files, stamps, o, &out);
  return out;
}

// ---------------------------------------------------------------------------
// visp

ImportOutput ImportVisp(const std::string& src, const ImportOptions& o) {
  ImportOutput out = NewImport("visp", src);
  RequireFolder(src);
  // chessboard-data.txt: "Chessboard", "9 x 6", "square size: 0.0236 m".
  const std::string cfile = (fs::path(src) / "chessboard-data.txt").string();
  std::ifstream cin(cfile);
  if (!cin) throw InputError(cfile, "", "cannot open (the board: 'COLS x ROWS' and 'square size: S m')");
  out.inputs.push_back(cfile);
  ChessboardOptions board = o.board;
  board.type = "chessboard";
  board.cols = board.rows = 0;
  board.square = 0;
  std::string line;
  int ln = 0;
  static const std::regex size_re("^\\s*([0-9]+)\\s*x\\s*([0-9]+)\\s*$");
  static const std::regex square_re("^\\s*square size\\s*:\\s*([0-9.eE+-]+)\\s*m\\s*$");
  while (std::getline(cin, line)) {
    ++ln;
    std::smatch m;
    const std::string t = Trim(line);
    if (std::regex_match(t, m, size_re)) {
      const std::optional<int64_t> c = DigitsAtMost(m[1].str(), 10000), r = DigitsAtMost(m[2].str(), 10000);
      if (!c || !r) throw InputError(cfile, "line " + std::to_string(ln), "board size '" + t + "': at most 10000 x 10000");
      board.cols = static_cast<int>(*c);
      board.rows = static_cast<int>(*r);
    } else if (std::regex_match(t, m, square_re)) {
      board.square = ParseNumber(m[1].str(), cfile, ln, "square size");
    } else if (!t.empty() && t != "Chessboard") {
      throw InputError(cfile, "line " + std::to_string(ln), "unexpected line '" + t + "'");
    }
  }
  if (board.cols < 3 || board.rows < 3 || !(board.square > 0))  // 3: OpenCV's detectors throw below
    throw InputError(cfile, "", "needs 'COLS x ROWS' (inner corners, each >= 3) and 'square size: S m'");
  // Stations: franka_image-N.png with franka_pose_rPe_N.yaml.
  static const std::regex img_re("^franka_image-([0-9]+)\\.png$");
  std::map<int, std::string> images;
  for (const auto& e : fs::directory_iterator(src)) {
    std::smatch m;
    const std::string n = e.path().filename().string();
    if (!e.is_regular_file() || !std::regex_match(n, m, img_re)) continue;
    const std::optional<int64_t> k = DigitsAtMost(m[1].str(), std::numeric_limits<int>::max());
    if (!k) throw InputError(e.path().string(), "", "station number beyond " + std::to_string(std::numeric_limits<int>::max()));
    images[static_cast<int>(*k)] = e.path().string();
  }
  if (images.empty()) throw InputError(src, "", "no franka_image-N.png");
  Dataset& d = out.dataset;
  d.name = o.name.empty() ? DefaultName(src) : o.name;
  FillTarget(&d, board);
  std::vector<std::string> files;
  std::vector<int64_t> stamps;
  for (const auto& [n, path] : images) {
    const std::string pfile = (fs::path(src) / ("franka_pose_rPe_" + std::to_string(n) + ".yaml")).string();
    if (!fs::is_regular_file(pfile)) throw InputError(pfile, "", "missing: the robot pose of station " + std::to_string(n));
    // ViSP vpPoseVector: rows: 6, cols: 1, data: [[tx], [ty], [tz], [tux], [tuy], [tuz]] (m, rad).
    const YamlMap y = YamlMap::LoadFile(pfile);
    if (y.GetInt("rows") != 6) y.Fail("rows", "expected 6 (a ViSP pose vector)");
    if (y.GetInt("cols") != 1) y.Fail("cols", "expected 1 (a ViSP pose vector)");
    const YAML::Node data = y.Raw("data");  // invalid when missing: IsSequence() would throw YAML::InvalidNode
    if (!y.Has("data") || !data.IsSequence() || data.size() != 6) y.Fail("data", "expected 6 rows [value]");
    double v[6];
    for (int k = 0; k < 6; ++k) {
      const YAML::Node r = data[k];
      if (!r.IsSequence() || r.size() != 1) y.Fail("data", "row " + std::to_string(k) + ": expected [value]");
      try {
        v[k] = r[0].as<double>();
      } catch (const std::exception&) {
        y.Fail("data", "row " + std::to_string(k) + ": not a number");
      }
      if (!std::isfinite(v[k])) y.Fail("data", "row " + std::to_string(k) + ": not finite");
    }
    y.Finish();
    out.inputs.push_back(pfile);
    RobotPose rp;
    rp.stamp_ns = static_cast<int64_t>(n) * kSecond;
    rp.T_base_tool = Pose(ExpQ(Eigen::Vector3d(v[3], v[4], v[5])), Eigen::Vector3d(v[0], v[1], v[2]));
    d.robot.push_back(rp);
    files.push_back(path);
    stamps.push_back(rp.stamp_ns);
  }
  d.robot_discrete = true;
  d.robot_file = "robot_poses.csv";
  ImportOptions oo = o;
  oo.board = board;
  DetectChessboardImages(files, stamps, oo, &out);
  const std::string camera_file = (fs::path(src) / "franka_camera.xml").string();
  if (fs::is_regular_file(camera_file)) {
    out.inputs.push_back(camera_file);
    d.camera.nominal_intrinsics = ReadVispCamera(camera_file, d.camera.width, d.camera.height, &out.notes);
  }
  return out;
}

// ---------------------------------------------------------------------------

void WriteImport(const ImportOutput& imp, const std::string& out_dir) {
  OutputDir out(out_dir, imp.inputs);
  WriteDataset(imp.dataset, fs::path(out.Path("problem.yaml")).parent_path().string());
  std::string log = "# rigcal import: what was read and why an image was skipped\n";
  log += "format: " + imp.format + "\n";
  log += "source: \"" + imp.source + "\"\n";
  const std::string stamps = !imp.stamps_note.empty()  ? imp.stamps_note
                             : imp.format == "visp"    ? "station index N * 1 s on the PC and the robot clock"
                             : imp.format == "bouguet" ? "image number N of ImageN * 1 s (PC clock)"
                                                       : "index k of the sorted image list * 1 s (PC clock)";
  log += "stamps: \"" + stamps + "\"\n";
  if (!imp.notes.empty()) {
    log += "notes:\n";
    for (const auto& n : imp.notes) log += "  - \"" + n + "\"\n";
  }
  int used = 0;
  for (const auto& e : imp.log) used += e.status == "used";
  log += "images: " + std::to_string(imp.log.size()) + "\n";
  log += "used: " + std::to_string(used) + "\n";
  log += "entries:\n";
  for (const auto& e : imp.log) {
    log += "  - {file: \"" + e.file + "\", stamp_ns: " + std::to_string(e.stamp_ns) + ", status: " + e.status +
           ", corners: " + std::to_string(e.corners);
    if (!e.reason.empty()) log += ", reason: \"" + e.reason + "\"";
    log += "}\n";
  }
  WriteFileAtomic(out.Path("import_log.yaml"), log);
  for (const auto& [name, text] : imp.extra_files) WriteFileAtomic(out.Path(name), text);
  // Validate what was written, in the staging folder, before it is committed.
  LoadDataset(out.Path("problem.yaml"));
  out.Commit();
}

}  // namespace rigcal
