// vnl: mrcal's corners.vnl (formats and conventions in rigcal/import/import.h).
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "import_util.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"

namespace fs = std::filesystem;

namespace rigcal {

using import_internal::kSecond;
using import_internal::IsRegularFile;
using import_internal::LineRef;
using import_internal::ParseNumber;

namespace {

// Whitespace-separated fields.
std::vector<std::string> Fields(const std::string& s) {
  std::vector<std::string> f;
  std::istringstream in(s);
  std::string x;
  while (in >> x) f.push_back(x);
  return f;
}

struct VnlImage {
  std::string file;
  int first_line = 0;
  int rows = 0;                           // data rows read for this image
  std::vector<int> ids;                   // valid corners
  std::vector<Eigen::Vector2d> uv;
};

}  // namespace

// corners.vnl, as mrcal.compute_chessboard_corners reads it: '#' lines are comments (the first, "# filename x y
// [level]", is the vnlog header); then rows "filename x y [level]". The rows of one image are contiguous: either
// exactly COLS * ROWS rows, the grid in row-major order (point k at column k % COLS, row k / COLS, x fastest),
// or one row "filename - -" (no board found). A point is not detected when x or y is '-' or < 0, or level is
// '-' or < 0. Point k is rigcal's corner id k = row * cols + col at (col, row) * spacing, as mrcal's
// ref_calibration_object. mrcal ignores images with 3 or fewer valid corners; so does this importer (logged).
// Stamps: image k in file order * 1 s (PC clock). Image size: of the first listed image found beside the vnl file
// (or by its path as written), else --size.
ImportOutput ImportVnl(const std::string& src, const ImportOptions& o) {
  ImportOutput out = import_internal::NewImport("vnl", src);
  const std::string file = fs::is_directory(src) ? (fs::path(src) / "corners.vnl").string() : src;
  const int W = o.board.cols, H = o.board.rows;
  RequireImportOptions("vnl", o);
  std::ifstream in(file);
  if (!in) throw InputError(file, "", "cannot open (mrcal corners.vnl: '# filename x y level')");
  out.inputs.push_back(file);
  std::vector<VnlImage> images;
  std::set<std::string> names;
  std::string line;
  int ln = 0;
  auto finish = [&](VnlImage& im) {
    if (im.rows != 1 && im.rows != W * H)
      throw InputError(file, LineRef(im.first_line), "image '" + im.file + "' has " + std::to_string(im.rows) +
                                                         " rows; expected " + std::to_string(W * H) +
                                                         " (the --board grid) or 1 ('-' = no board)");
  };
  while (std::getline(in, line)) {
    ++ln;
    const std::string t = import_internal::Trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto f = Fields(t);
    if (f.size() != 3 && f.size() != 4)
      throw InputError(file, LineRef(ln), "expected 'filename x y [level]', got " + std::to_string(f.size()) + " fields");
    if (images.empty() || images.back().file != f[0]) {
      if (!images.empty()) finish(images.back());
      if (!names.insert(f[0]).second)
        throw InputError(file, LineRef(ln), "the rows of image '" + f[0] + "' are not contiguous");
      images.emplace_back();
      images.back().file = f[0];
      images.back().first_line = ln;
    }
    VnlImage& im = images.back();
    const int k = im.rows++;
    if (k >= W * H) continue;  // reported by finish()
    bool valid = f[1] != "-" && f[2] != "-";
    Eigen::Vector2d uv(0, 0);
    if (valid) {
      uv = Eigen::Vector2d(ParseNumber(f[1], file, ln, "x (px)"), ParseNumber(f[2], file, ln, "y (px)"));
      valid = uv.x() >= 0 && uv.y() >= 0;
    }
    if (valid && f.size() == 4) valid = f[3] != "-" && ParseNumber(f[3], file, ln, "level") >= 0;
    if (valid) {
      im.ids.push_back(k);
      im.uv.push_back(uv);
    }
  }
  if (images.empty()) throw InputError(file, "", "no data rows");
  finish(images.back());

  Dataset& d = out.dataset;
  d.name = o.name;
  if (d.name.empty()) d.name = fs::path(file).parent_path().filename().string();
  if (d.name.empty()) d.name = "vnl";
  d.target.type = "checkerboard";
  d.target.cols = W;
  d.target.rows = H;
  d.target.square = o.board.square;
  MakeCheckerboardPoints(&d.target);
  d.camera.model = o.model;
  d.camera.detections_file = "cam0_corners.csv";
  // Image size: the first image that can be read, else --size.
  for (const auto& im : images) {
    for (const fs::path p : {fs::path(file).parent_path() / im.file, fs::path(im.file)}) {
      if (!IsRegularFile(p)) continue;
      const cv::Mat m = ReadGrayImage(p.string());
      if (m.empty()) continue;
      d.camera.width = m.cols;
      d.camera.height = m.rows;
      break;
    }
    if (d.camera.width > 0) break;
  }
  if (d.camera.width == 0) {
    d.camera.width = o.width;
    d.camera.height = o.height;
  }
  if (d.camera.width <= 0 || d.camera.height <= 0)
    throw InputError(file, "", "no listed image could be read for the image size: give --size WxH");
  for (size_t i = 0; i < images.size(); ++i) {
    const VnlImage& im = images[i];
    ImportLogEntry e;
    e.file = im.file;
    e.stamp_ns = static_cast<int64_t>(i) * kSecond;
    e.corners = static_cast<int>(im.ids.size());
    if (im.rows == 1) {
      e.status = "skipped";
      e.reason = "no board detected ('-' row)";
    } else if (im.ids.size() <= 3) {
      e.status = "skipped";
      e.reason = std::to_string(im.ids.size()) + " valid corners (mrcal needs more than 3)";
    } else {
      for (const auto& uv : im.uv)
        if (uv.x() > d.camera.width - 1 || uv.y() > d.camera.height - 1)
          throw InputError(file, LineRef(im.first_line), "image '" + im.file + "': a corner lies outside the " +
                                                             std::to_string(d.camera.width) + "x" +
                                                             std::to_string(d.camera.height) + " image");
      ImageObs obs;
      obs.stamp_ns = e.stamp_ns;
      obs.ids = im.ids;
      obs.uv = im.uv;
      d.images.push_back(obs);
      e.status = "used";
    }
    out.log.push_back(e);
  }
  if (d.images.empty()) throw InputError(file, "", "no image with more than 3 valid corners");
  out.stamps_note = "index k of the image in corners.vnl (file order) * 1 s (PC clock)";
  out.notes.push_back("corners of decimation level > 0 (mrcal weight 2^-level) kept at full weight: rigcal has one "
                      "corner noise, noise.corner_px");
  return out;
}

}  // namespace rigcal
