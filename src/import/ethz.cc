// ethz importer (conventions in rigcal/import/ethz.h).
#include "rigcal/import/ethz.h"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "import_util.h"
#include "rigcal/core/error.h"

namespace rigcal {

namespace fs = std::filesystem;

namespace {

constexpr const char* kHingeSuffix = "_base_link_sr300_hinge.csv";
constexpr const char* kTargetSuffix = "_target_ir.csv";

std::string Where(int line) { return "line " + std::to_string(line); }

// The one file in `dir` whose name ends in `suffix`.
std::string FindBySuffix(const std::string& dir, const std::string& suffix) {
  std::vector<std::string> hits;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.size() >= suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
      hits.push_back(e.path().string());
  }
  if (hits.size() != 1)
    throw InputError(dir, "folder", "expected exactly one file named *" + suffix + ", found " +
                                         std::to_string(hits.size()));
  return hits[0];
}

struct StampedPose {
  int64_t stamp_ns;
  Pose T;
};

// t, x, y, z, qx, qy, qz, qw per line, no header; stamps strictly increasing; quaternion unit within 1e-6.
std::vector<StampedPose> ReadPoseCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "file", "cannot be read");
  std::vector<StampedPose> out;
  std::string line;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) throw InputError(path, Where(ln), "empty line");
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      const size_t a = tok.find_first_not_of(" \t"), b = tok.find_last_not_of(" \t");
      f.push_back(a == std::string::npos ? "" : tok.substr(a, b - a + 1));
    }
    if (f.size() != 8) throw InputError(path, Where(ln), "expected 8 fields (t, x, y, z, qx, qy, qz, qw), got " +
                                                            std::to_string(f.size()));
    StampedPose sp;
    sp.stamp_ns = DecimalSecondsToNs(f[0], path, ln);
    double v[7];
    for (int k = 0; k < 7; ++k) {
      char* end = nullptr;
      v[k] = std::strtod(f[k + 1].c_str(), &end);
      if (f[k + 1].empty() || *end != '\0' || !std::isfinite(v[k]))
        throw InputError(path, Where(ln), "field " + std::to_string(k + 2) + " '" + f[k + 1] + "' is not a finite number");
    }
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (std::abs(q.norm() - 1.0) > 1e-6)
      throw InputError(path, Where(ln), "quaternion norm " + std::to_string(q.norm()) + " is not 1 within 1e-6");
    sp.T = Pose(q.normalized(), Eigen::Vector3d(v[0], v[1], v[2]));
    if (!out.empty() && sp.stamp_ns <= out.back().stamp_ns)
      throw InputError(path, Where(ln), "stamp " + f[0] + " s is not after the previous line's (must increase)");
    out.push_back(sp);
  }
  if (out.empty()) throw InputError(path, "line 1", "no poses");
  return out;
}

}  // namespace

int64_t DecimalSecondsToNs(const std::string& text, const std::string& file, int line) {
  size_t i = 0;
  bool neg = false;
  if (i < text.size() && (text[i] == '-' || text[i] == '+')) neg = text[i++] == '-';
  int64_t sec = 0, frac = 0;
  int digits = 0, frac_digits = 0;
  bool round_up = false;
  for (; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i, ++digits) {
    if (sec > (INT64_MAX / 1000000000 - 9) / 10)
      throw InputError(file, Where(line), "stamp '" + text + "' s is out of range");
    sec = sec * 10 + (text[i] - '0');
  }
  if (i < text.size() && text[i] == '.') {
    for (++i; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i, ++frac_digits) {
      if (frac_digits < 9) frac = frac * 10 + (text[i] - '0');
      else if (frac_digits == 9) round_up = text[i] >= '5';
    }
  }
  if (i != text.size() || digits + frac_digits == 0)
    throw InputError(file, Where(line), "stamp '" + text + "' is not a decimal number of seconds ([-]digits[.digits])");
  for (int k = frac_digits; k < 9; ++k) frac *= 10;
  const int64_t ns = sec * 1000000000 + frac + (round_up ? 1 : 0);
  return neg ? -ns : ns;
}

ImportOutput ImportEthz(const std::string& src, const ImportOptions& o, bool target_from_camera) {
  if (!fs::is_directory(src)) throw InputError(src, "SRC", "expected the folder of the ETH robot-arm CSV files");
  const std::string hinge = FindBySuffix(src, kHingeSuffix);
  const std::string target = FindBySuffix(src, kTargetSuffix);
  ImportOutput out = import_internal::NewImport("ethz", src);
  out.inputs = {hinge, target};
  Dataset& d = out.dataset;
  d.name = !o.name.empty() ? o.name : fs::path(src).lexically_normal().filename().string();
  if (d.name.empty()) d.name = fs::path(src).lexically_normal().parent_path().filename().string();
  d.target.type = "";  // no corners: no target section
  for (const auto& p : ReadPoseCsv(hinge)) d.robot.push_back(RobotPose{p.stamp_ns, p.T});
  for (const auto& p : ReadPoseCsv(target)) d.target_poses.push_back(TargetPoseObs{p.stamp_ns, target_from_camera ? p.T.Inverse() : p.T});
  out.stamps_note = "the files' decimal seconds as int64 ns (exact): hinge poses on the robot clock, target poses "
                    "on the PC clock";
  out.notes.push_back(std::string("robot poses: ") + fs::path(hinge).filename().string() + " (T_base_tool, " +
                      std::to_string(d.robot.size()) + " poses)");
  out.notes.push_back(std::string("target poses: ") + fs::path(target).filename().string() + " (" +
                      std::to_string(d.target_poses.size()) + " poses) " +
                      (target_from_camera ? "read as T_target_cam and inverted to T_cam_target"
                                          : "written as given (as T_cam_target)"));
  return out;
}

}  // namespace rigcal
