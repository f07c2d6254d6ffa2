// Comparison of two results against the truth (conventions in compare.h).
#include "rigcal/stepwise/compare.h"

#include "rigcal/io/dataset.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/joint_solver.h"

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "rigcal/core/lie.h"

namespace rigcal {
namespace stepwise {

namespace {

std::string Fmt(std::optional<double> v, const char* fmt = "%.6g") {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, *v);
  return buf;
}

std::string FmtRound(std::optional<double> v) { return Fmt(v, "%.17g"); }

// "T_tool_cam.rx" -> group "T_tool_cam", axis 0; nullopt-like (-1) for non-rotation names.
int RotationAxis(const std::string& name, std::string* group) {
  const size_t dot = name.rfind('.');
  if (dot == std::string::npos || name.compare(0, 2, "T_") != 0) return -1;
  const std::string s = name.substr(dot + 1);
  if (s.size() != 2 || s[0] != 'r' || s[1] < 'x' || s[1] > 'z') return -1;
  *group = name.substr(0, dot);
  return s[1] - 'x';
}

// Rotation group of a result: the rotation vector when all three components are present.
std::optional<Eigen::Vector3d> RotVecOfResult(const Result& r, const std::string& g) {
  const char* kAx = "xyz";
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    const Estimate* e = r.Find(g + ".r" + kAx[i]);
    if (!e) return std::nullopt;
    v[i] = e->value;
  }
  return v;
}

std::optional<Eigen::Vector3d> RotVecOfTruth(const std::map<std::string, double>& t, const std::string& g) {
  const char* kAx = "xyz";
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    auto it = t.find(g + ".r" + kAx[i]);
    if (it == t.end()) return std::nullopt;
    v[i] = it->second;
  }
  return v;
}

// Errors of one result against the truth, by name (rotations as phi components).
std::map<std::string, double> Errors(const Result& r, const std::map<std::string, double>& truth,
                                     std::set<std::string>* fallback) {
  std::map<std::string, double> err;
  for (const auto& e : r.estimates) {
    auto it = truth.find(e.name);
    if (it == truth.end()) continue;
    std::string g;
    const int ax = RotationAxis(e.name, &g);
    if (ax >= 0) {
      const auto ve = RotVecOfResult(r, g);
      const auto vt = RotVecOfTruth(truth, g);
      if (ve && vt) {
        err[e.name] = RotationErrorLeft(ExpQ<double>(*vt), ExpQ<double>(*ve))[ax];
        continue;
      }
      if (fallback) fallback->insert(e.name);
    }
    err[e.name] = it->second - e.value;
  }
  return err;
}

struct GroupDef {
  std::string group;
  std::string measure;
  std::vector<std::string> names;
  std::string display_unit;
  double scale;   // SI -> display
  bool angle;     // members form a rotation vector error: norm = angle
};

// The summary's groups; with several cameras (T_cam0_camK in either result) also camera K's pose in camera 0 and
// its intrinsics.
std::vector<GroupDef> GroupDefs(const Result& a, const Result& b) {
  const double kDeg = 180.0 / 3.14159265358979323846;
  auto t = [](const std::string& g) { return std::vector<std::string>{g + ".tx", g + ".ty", g + ".tz"}; };
  auto r = [](const std::string& g) { return std::vector<std::string>{g + ".rx", g + ".ry", g + ".rz"}; };
  std::vector<GroupDef> defs = {
      {"lever arm", "|p_cam_imu error|", t("T_cam_imu"), "mm", 1e3, false},
      {"clock offset", "|offset error|", {"clock.offset"}, "ms", 1e3, false},
      {"target pose", "translation error", t("T_base_target"), "mm", 1e3, false},
      {"target pose", "rotation error angle", r("T_base_target"), "deg", kDeg, true},
      {"hand-eye", "translation error", t("T_tool_cam"), "mm", 1e3, false},
      {"hand-eye", "rotation error angle", r("T_tool_cam"), "deg", kDeg, true},
      {"IMU rotation", "R_cam_imu error angle", r("T_cam_imu"), "deg", kDeg, true},
      {"intrinsics", "|(fx, fy, cx, cy) error|", {"camera.fx", "camera.fy", "camera.cx", "camera.cy"}, "px", 1.0, false},
      {"intrinsics", "|(k1, k2, p1, p2, k3) error|",
       {"camera.k1", "camera.k2", "camera.p1", "camera.p2", "camera.k3"}, "1", 1.0, false},
  };
  for (int k = 1; k <= 15; ++k) {
    const std::string pose = "T_cam0_cam" + std::to_string(k), cam = "cam" + std::to_string(k);
    if (!a.Find(pose + ".tx") && !b.Find(pose + ".tx")) continue;
    const std::string pre = cam + ".camera.";
    defs.push_back({cam + " in cam0", "translation error", t(pose), "mm", 1e3, false});
    defs.push_back({cam + " in cam0", "rotation error angle", r(pose), "deg", kDeg, true});
    defs.push_back({cam + " intrinsics", "|(fx, fy, cx, cy) error|", {pre + "fx", pre + "fy", pre + "cx", pre + "cy"},
                    "px", 1.0, false});
  }
  return defs;
}

// Norm of the group's errors; nullopt when a member has no error (not estimated or no truth).
std::optional<double> GroupNorm(const GroupDef& g, const std::map<std::string, double>& err) {
  double ss = 0;
  for (const auto& n : g.names) {
    auto it = err.find(n);
    if (it == err.end()) return std::nullopt;
    ss += it->second * it->second;
  }
  return std::sqrt(ss) * g.scale;
}

}  // namespace

double DisplayScale(const std::string& u, std::string* display_unit) {
  if (u == "m") {
    *display_unit = "mm";
    return 1e3;
  }
  if (u == "rad") {
    *display_unit = "deg";
    return 180.0 / 3.14159265358979323846;
  }
  if (u == "s") {
    *display_unit = "ms";
    return 1e3;
  }
  *display_unit = u;
  return 1.0;
}

Comparison Compare(const Result& a, const Result& b, const std::vector<TruthValue>& truth_list,
                   const std::string& a_label, const std::string& b_label) {
  Comparison c;
  c.a_label = a_label;
  c.b_label = b_label;
  c.has_truth = !truth_list.empty();
  std::map<std::string, double> truth;
  for (const auto& t : truth_list) truth[t.name] = t.value;
  std::set<std::string> fa, fb;
  const auto ea = Errors(a, truth, &fa);
  const auto eb = Errors(b, truth, &fb);
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const Result* r : {&a, &b})
    for (const auto& e : r->estimates)
      if (seen.insert(e.name).second) names.push_back(e.name);
  for (const auto& n : names) {
    ComparisonRow row;
    row.name = n;
    const Estimate* x = a.Find(n);
    const Estimate* y = b.Find(n);
    row.unit = x ? x->unit : y->unit;
    if (truth.count(n)) row.truth = truth.at(n);
    if (x) {
      row.a = x->value;
      row.a_sigma = x->sigma;
      if (ea.count(n)) row.a_error = ea.at(n);
    }
    if (y) {
      row.b = y->value;
      row.b_sigma = y->sigma;
      if (eb.count(n)) row.b_error = eb.at(n);
    }
    if (row.a_error && row.a_sigma && *row.a_sigma > 0) row.a_nsigma = std::abs(*row.a_error) / *row.a_sigma;
    if (fa.count(n) || fb.count(n)) row.note = "rotation group incomplete: component difference";
    c.rows.push_back(row);
  }
  for (const auto& g : GroupDefs(a, b)) {
    GroupVerdict v;
    v.group = g.group;
    v.measure = g.measure + " [" + g.display_unit + "]";
    v.a_error = GroupNorm(g, ea);
    v.b_error = GroupNorm(g, eb);
    bool any = false;
    for (const auto& n : g.names) any = any || a.Find(n) || b.Find(n);
    if (!any) continue;
    if (!c.has_truth) {
      v.verdict = "no truth";
    } else if (!v.a_error && !v.b_error) {
      v.verdict = "not comparable";
    } else if (!v.b_error) {
      v.verdict = a_label + " only";
    } else if (!v.a_error) {
      v.verdict = b_label + " only";
    } else if (*v.a_error < *v.b_error) {
      v.verdict = a_label + " closer";
    } else if (*v.b_error < *v.a_error) {
      v.verdict = b_label + " closer";
    } else {
      v.verdict = "equal";
    }
    c.summary.push_back(v);
  }
  return c;
}

namespace {

std::vector<std::vector<std::string>> DisplayCells(const Comparison& c, std::vector<std::string>* header) {
  *header = {"parameter", "unit"};
  if (c.has_truth) header->push_back("truth");
  for (const std::string& s : {c.a_label, c.a_label + " sigma", c.b_label, c.b_label + " sigma"}) header->push_back(s);
  if (c.has_truth)
    for (const std::string& s : {c.a_label + " error", c.b_label + " error", c.a_label + " |err|/sigma"})
      header->push_back(s);
  std::vector<std::vector<std::string>> rows;
  for (const auto& r : c.rows) {
    std::string du;
    const double k = DisplayScale(r.unit, &du);
    auto sc = [&](std::optional<double> v) { return v ? std::optional<double>(*v * k) : std::nullopt; };
    std::vector<std::string> cells = {r.name + (r.note.empty() ? "" : " *"), du};
    if (c.has_truth) cells.push_back(Fmt(sc(r.truth)));
    cells.push_back(Fmt(sc(r.a)));
    cells.push_back(r.a ? (r.a_sigma ? Fmt(sc(r.a_sigma), "%.3g") : "-") : "");
    cells.push_back(Fmt(sc(r.b)));
    cells.push_back(r.b ? (r.b_sigma ? Fmt(sc(r.b_sigma), "%.3g") : "-") : "");
    if (c.has_truth) {
      cells.push_back(Fmt(sc(r.a_error), "%.4g"));
      cells.push_back(Fmt(sc(r.b_error), "%.4g"));
      cells.push_back(Fmt(r.a_nsigma, "%.3g"));
    }
    rows.push_back(cells);
  }
  return rows;
}

std::string SummaryLines(const Comparison& c, bool markdown) {
  std::string s;
  if (markdown) {
    s += "| group | measure | " + c.a_label + " | " + c.b_label + " | verdict |\n|---|---|---:|---:|---|\n";
  } else {
    s += "summary (error norms against the truth):\n";
  }
  int group_width = 13;  // the widest group name (camera K's with several cameras)
  for (const auto& v : c.summary) group_width = std::max(group_width, static_cast<int>(v.group.size()));
  for (const auto& v : c.summary) {
    if (markdown) {
      s += "| " + v.group + " | " + v.measure + " | " + Fmt(v.a_error, "%.4g") + " | " + Fmt(v.b_error, "%.4g") + " | " +
           v.verdict + " |\n";
    } else {
      char buf[256];
      std::snprintf(buf, sizeof(buf), "  %-*s %-36s %s %-10s %s %-10s -> %s\n", group_width, v.group.c_str(),
                    v.measure.c_str(),
                    c.a_label.c_str(), (v.a_error ? Fmt(v.a_error, "%.4g") : "-").c_str(), c.b_label.c_str(),
                    (v.b_error ? Fmt(v.b_error, "%.4g") : "-").c_str(), v.verdict.c_str());
      s += buf;
    }
  }
  return s;
}

// The note under the table: with a truth, how the errors are defined; without one it says nothing of a truth.
std::string ConventionNote(const Comparison& c) {
  if (c.has_truth)
    return "error = truth - estimate; rotations: phi = Log(R_true R_est^T) per component (deg); "
           "'-' = no sigma given; * = rotation group incomplete (component difference)";
  return "no truth given: the two results side by side; rotations as rotation vectors of R_a_b (deg); "
         "'-' = no sigma given";
}

}  // namespace

std::string ComparisonToText(const Comparison& c) {
  std::vector<std::string> header;
  const auto rows = DisplayCells(c, &header);
  std::vector<size_t> w(header.size());
  for (size_t j = 0; j < header.size(); ++j) w[j] = header[j].size();
  for (const auto& r : rows)
    for (size_t j = 0; j < r.size(); ++j) w[j] = std::max(w[j], r[j].size());
  std::string s;
  auto line = [&](const std::vector<std::string>& cells) {
    for (size_t j = 0; j < cells.size(); ++j) {
      const std::string& x = cells[j];
      const std::string pad(w[j] - x.size(), ' ');
      s += (j < 2 ? x + pad : pad + x) + (j + 1 < cells.size() ? "  " : "");
    }
    s += "\n";
  };
  line(header);
  for (const auto& r : rows) line(r);
  s += ConventionNote(c) + "\n";
  if (c.has_truth) s += "\n" + SummaryLines(c, false);
  if (!c.residual_section.empty()) s += "\n" + c.residual_section;
  return s;
}

std::string ComparisonToMarkdown(const Comparison& c) {
  std::vector<std::string> header;
  const auto rows = DisplayCells(c, &header);
  std::string s = "# Comparison: " + c.a_label + " vs " + c.b_label + "\n\n|";
  for (const auto& h : header) s += " " + h + " |";
  s += "\n|";
  for (size_t j = 0; j < header.size(); ++j) s += j < 2 ? "---|" : "---:|";
  s += "\n";
  for (const auto& r : rows) {
    s += "|";
    for (const auto& x : r) s += " " + x + " |";
    s += "\n";
  }
  s += "\n" + ConventionNote(c) + "\n";
  if (c.has_truth) s += "\n## Summary\n\n" + SummaryLines(c, true);
  if (!c.residual_section.empty()) s += "\n" + c.residual_section;
  return s;
}

std::string ComparisonToCsv(const Comparison& c) {
  std::string s = "name,unit,truth,a,a_sigma,b,b_sigma,a_error,b_error,a_error_in_sigmas\n";
  for (const auto& r : c.rows) {
    s += r.name + "," + r.unit + "," + FmtRound(r.truth) + "," + FmtRound(r.a) + "," + FmtRound(r.a_sigma) + "," +
         FmtRound(r.b) + "," + FmtRound(r.b_sigma) + "," + FmtRound(r.a_error) + "," + FmtRound(r.b_error) + "," +
         FmtRound(r.a_nsigma) + "\n";
  }
  return s;
}

// Residual RMS per sensor that each parameter set achieves on the same data: the trajectory is
// re-fitted to the robot poses alone with the set's calibration held (the same for both), then every
// camera, gyro, accelerometer and robot residual is evaluated without robust losses. What a result
// lacks (e.g. the protocol's IMU scale and biases) stays at its nominal value (identity, zero).
std::string ResidualSectionHook(const Result& a, const Result& b, const std::string& problem_yaml) {
  const std::string problem = !problem_yaml.empty() ? problem_yaml : a.dataset.empty() ? b.dataset : a.dataset;
  if (problem.empty()) return "";
  // The dataset as result.yaml names it is relative to where solve ran: from elsewhere the section is left out
  // (with --problem a missing file is bad input, as any input).
  if (problem_yaml.empty() && !std::filesystem::exists(problem)) {
    std::fprintf(stderr, "compare: warning: the data '%s' (result.yaml's dataset) is not found from here; the "
                 "residual section is left out (pass --problem FILE)\n", problem.c_str());
    return "## Residuals on the same data\n\nNot computed: the data '" + problem +
           "' (result.yaml's dataset, relative to where solve ran) is not found from here; pass --problem FILE.\n";
  }
  const Dataset d = LoadDataset(problem);
  if (!d.has_robot()) return "";
  const JointConfig config = LoadJointConfig("");
  auto stats = [&](const Result& r) {
    CalibState s = StateFromResult(r, d);
    RefitTrajectory(d, config, &s);
    return EvaluateResiduals(d, s, config);
  };
  const auto sa = stats(a), sb = stats(b);
  std::string out = "## Residuals on the same data\n\nRMS per component, the trajectory re-fitted to the robot poses with each "
                    "parameter set held; no robust loss. Data: " + problem + "\n\n";
  out += "| sensor | unit | " + a.method + " | " + b.method + " | " + a.method + " / noise | " + b.method + " / noise |\n";
  out += "| --- | --- | ---: | ---: | ---: | ---: |\n";
  char buf[256];
  for (const char* k : {"camera", "gyro", "accel", "robot_position", "robot_rotation"}) {
    const auto ia = sa.find(k), ib = sb.find(k);
    if (ia == sa.end() && ib == sb.end()) continue;
    auto cell = [](const std::map<std::string, SensorResiduals>::const_iterator& it,
                   const std::map<std::string, SensorResiduals>& m, bool normalized) {
      char c[64];
      if (it == m.end()) return std::string("-");
      std::snprintf(c, sizeof c, "%.4g", normalized ? it->second.normalized_rms : it->second.rms);
      return std::string(c);
    };
    const std::string unit = ia != sa.end() ? ia->second.unit : ib->second.unit;
    std::snprintf(buf, sizeof buf, "| %s | %s | %s | %s | %s | %s |\n", k, unit.c_str(), cell(ia, sa, false).c_str(),
                  cell(ib, sb, false).c_str(), cell(ia, sa, true).c_str(), cell(ib, sb, true).c_str());
    out += buf;
  }
  out += "\n(\"/ noise\": RMS of the residuals whitened by the dataset's noise figures; 1 is what the noise alone gives.)\n";
  return out;
}

}  // namespace stepwise
}  // namespace rigcal
