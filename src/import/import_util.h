// Small text helpers shared by the importers (internal to rigcal_import).
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>


#include "image_reader.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"

namespace rigcal {
namespace import_internal {

constexpr int64_t kSecond = 1000000000LL;

inline std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

inline std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

inline std::string LineRef(int line) { return "line " + std::to_string(line); }

// A finite double; InputError naming file, line and the field otherwise.
inline double ParseNumber(const std::string& text, const std::string& file, int line, const std::string& what) {
  const std::string t = Trim(text);
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || *end != '\0' || !std::isfinite(v))
    throw InputError(file, LineRef(line), what + ": not a finite number: '" + t + "'");
  return v;
}

// A decimal int64 (a nanosecond stamp, an id); InputError otherwise.
inline int64_t ParseInt64(const std::string& text, const std::string& file, int line, const std::string& what) {
  const std::string t = Trim(text);
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(t.c_str(), &end, 10);
  if (t.empty() || *end != '\0' || errno == ERANGE)
    throw InputError(file, LineRef(line), what + ": not an integer: '" + t + "'");
  return v;
}

// Reads a comma-separated file whose first line is a '#' header (checked against `expected_fields` columns when
// > 0); calls row(fields, line_number) for every further non-empty line. Blank lines inside are an error.
template <typename F>
void ReadCsvRows(const std::string& file, size_t expected_fields, F row) {
  std::ifstream in(file);
  if (!in) throw InputError(file, "", "cannot open");
  std::string line;
  int ln = 0;
  bool blank_seen = false;
  while (std::getline(in, line)) {
    ++ln;
    const std::string t = Trim(line);
    if (ln == 1) {
      if (t.empty() || t[0] != '#') throw InputError(file, LineRef(1), "expected a header line starting with '#'");
      const size_t n = Split(t, ',').size();
      if (expected_fields > 0 && n != expected_fields)
        throw InputError(file, LineRef(1), "header has " + std::to_string(n) + " columns, expected " +
                                               std::to_string(expected_fields));
      continue;
    }
    if (t.empty()) {
      blank_seen = true;
      continue;
    }
    if (blank_seen) throw InputError(file, LineRef(ln), "record after a blank line");
    const auto f = Split(t, ',');
    if (expected_fields > 0 && f.size() != expected_fields)
      throw InputError(file, LineRef(ln), "expected " + std::to_string(expected_fields) + " fields, got " +
                                              std::to_string(f.size()));
    row(f, ln);
  }
  if (ln == 0) throw InputError(file, "", "empty file (expected a '#' header line)");
}

// %.17g (round-trip exact).
inline std::string G17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

// The shortest of %.15g, %.16g, %.17g that reads back as the same double (for files people read).
inline std::string Shortest(double v) {
  char buf[40];
  for (int prec : {15, 16, 17}) {
    std::snprintf(buf, sizeof(buf), "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// Reads `path` in grey and returns detect(gray); an unreadable file is a reason, not an exception.
template <class Detect>
ChessboardDetection DetectInImageFile(const std::string& path, Detect detect) {
  const cv::Mat gray = ReadGrayImage(path);
  if (gray.empty()) {
    ChessboardDetection det;
    det.reason = "unreadable image (cv::imread failed)";
    return det;
  }
  return detect(gray);
}

// An empty import of `format` from `src` (the start of every importer).
inline ImportOutput NewImport(const std::string& format, const std::string& src) {
  ImportOutput out;
  out.format = format;
  out.source = src;
  return out;
}

// A run of decimal digits (as a regex captured it) as a number when it is at most `max`, else nullopt (std::stoll
// threw std::out_of_range for a long run).
inline std::optional<int64_t> DigitsAtMost(const std::string& digits, int64_t max) {
  int64_t v = 0;
  for (const char c : digits) {
    if (c < '0' || c > '9') return std::nullopt;
    if (v > (max - (c - '0')) / 10) return std::nullopt;
    v = v * 10 + (c - '0');
  }
  if (digits.empty()) return std::nullopt;
  return v;
}

// Whether `p` is a regular file, false when it cannot be asked: a path made of a file's content (an image
// name in a corners file) may be too long or otherwise invalid, which fs::is_regular_file(p) throws for.
inline bool IsRegularFile(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_regular_file(p, ec);
}

// The dataset's default name: the source folder's (or, for a file, its folder's) name.
inline std::string DefaultName(const std::string& src) {
  namespace fs = std::filesystem;
  fs::path p = fs::absolute(fs::path(src)).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  if (fs::is_regular_file(p)) p = p.parent_path();
  return p.filename().string();
}

// Nanoseconds of a shift given in s, rounded to the nearest ns.
inline int64_t ShiftNs(double seconds) { return static_cast<int64_t>(std::llround(seconds * 1e9)); }

// IMU CSV with 7 columns: stamp ns, w (rad/s) x y z, a (m/s^2) x y z; strictly increasing stamps.
inline std::vector<ImuSample> ReadImu7(const std::string& file) {
  std::vector<ImuSample> imu;
  ReadCsvRows(file, 7, [&](const std::vector<std::string>& f, int ln) {
    ImuSample s;
    s.stamp_ns = ParseInt64(f[0], file, ln, "timestamp (ns)");
    for (int k = 0; k < 3; ++k) s.gyro[k] = ParseNumber(f[1 + k], file, ln, "angular rate (rad/s)");
    for (int k = 0; k < 3; ++k) s.accel[k] = ParseNumber(f[4 + k], file, ln, "acceleration (m/s^2)");
    if (!imu.empty() && s.stamp_ns <= imu.back().stamp_ns)
      throw InputError(file, LineRef(ln), "stamp " + std::to_string(s.stamp_ns) +
                                              " ns is not after the previous one (stamps must strictly increase)");
    imu.push_back(s);
  });
  if (imu.empty()) throw InputError(file, LineRef(2), "no IMU samples");
  return imu;
}

}  // namespace import_internal
}  // namespace rigcal
