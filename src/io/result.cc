// result.yaml and ground_truth.yaml (DESIGN.md schema).
//
// result.yaml layout (written by hand for stable, readable output; free-form
// nodes `solver` and `extra` through YAML::Emitter):
//   format, method, dataset, conventions,
//   derived blocks: for every estimate "a.b.c" a nested map a: {b: {c: value}};
//     groups T_x with rx, ry, rz also get quaternion_xyzw = ExpQ([rx, ry, rz]) as [x, y, z, w],
//   estimates (flat list: name, value, sigma or null, unit[, status]),
//   covariance {names, matrix}, correlation C_ij / sqrt(C_ii C_jj) (null where a diagonal is <= 0),
//   variance_factor, residuals per sensor, solver, then every top-level key of `extra`.
// Doubles are written as the shortest decimal that reads back to the same double.
#include "rigcal/io/result.h"

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/output.h"
#include "rigcal/core/yaml_reader.h"
#include "text_util.h"

namespace rigcal {

using io_internal::ShortestDouble;
using io_internal::YamlString;

const Estimate* Result::Find(const std::string& name) const {
  for (const auto& e : estimates)
    if (e.name == name) return &e;
  return nullptr;
}

namespace {

// Keys written by ResultToYaml itself; `extra` must not use them.
const std::set<std::string> kReservedKeys = {"format",  "method",          "dataset",   "conventions", "estimates",
                                             "covariance", "correlation", "variance_factor", "residuals", "solver"};

std::string FirstSegment(const std::string& name) { return name.substr(0, name.find('.')); }

// A tree of the derived blocks, in the order of first appearance.
struct Tree {
  std::vector<std::string> order;
  std::map<std::string, Tree> children;
  std::optional<double> value;
  std::string extra_line;  // e.g. quaternion_xyzw, appended after the children

  Tree& Child(const std::string& k) {
    if (!children.count(k)) order.push_back(k);
    return children[k];
  }
};

void EmitTree(const Tree& t, int indent, std::string* out) {
  const std::string pad(indent, ' ');
  for (const auto& k : t.order) {
    const Tree& c = t.children.at(k);
    if (c.value && c.order.empty()) {
      *out += pad + YamlString(k) + ": " + ShortestDouble(*c.value) + "\n";
    } else {
      *out += pad + YamlString(k) + ":\n";
      EmitTree(c, indent + 2, out);
    }
  }
  if (!t.extra_line.empty()) *out += pad + t.extra_line + "\n";
}

std::string EmitNode(const YAML::Node& node) {
  YAML::Emitter em;
  em.SetDoublePrecision(17);
  em.SetFloatPrecision(9);
  em << node;
  return std::string(em.c_str()) + "\n";
}

std::string MatrixRows(const Eigen::MatrixXd& m, int indent, bool null_nonfinite) {
  std::string s;
  const std::string pad(indent, ' ');
  for (int i = 0; i < m.rows(); ++i) {
    s += pad + "- [";
    for (int j = 0; j < m.cols(); ++j) {
      if (j) s += ", ";
      s += (null_nonfinite && !std::isfinite(m(i, j))) ? std::string("null") : ShortestDouble(m(i, j));
    }
    s += "]\n";
  }
  return s;
}

std::string NameList(const std::vector<std::string>& names) {
  std::string s = "[";
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + YamlString(names[i]);
  return s + "]";
}

}  // namespace

std::string ResultToYaml(const Result& r) {
  std::string y;
  y += "format: " + YamlString(r.format) + "\n";
  y += "method: " + YamlString(r.method) + "\n";
  y += "dataset: " + YamlString(r.dataset) + "\n";
  y += "conventions: {T_a_b: \"p_a = T_a_b * p_b\", rotation: \"rotation vector (full angle) of R_a_b; sigma of phi in "
       "R = Exp(phi) R_hat (left)\", time: \"s; t_robot = t_pc + clock.offset\"}\n";

  // Derived blocks.
  Tree root;
  for (const auto& e : r.estimates) {
    Tree* t = &root;
    size_t start = 0;
    while (true) {
      const size_t dot = e.name.find('.', start);
      t = &t->Child(e.name.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    t->value = e.value;
  }
  for (const auto& k : root.order) {
    if (kReservedKeys.count(k)) throw std::invalid_argument("ResultToYaml: estimate group '" + k + "' is a reserved key");
    Tree& g = root.children[k];
    if (k.rfind("T_", 0) == 0 && g.children.count("rx") && g.children.count("ry") && g.children.count("rz")) {
      const Eigen::Vector3d rv(g.children["rx"].value.value_or(0.0), g.children["ry"].value.value_or(0.0),
                               g.children["rz"].value.value_or(0.0));
      const Eigen::Quaterniond q = ExpQ(rv);
      g.extra_line = "quaternion_xyzw: [" + ShortestDouble(q.x()) + ", " + ShortestDouble(q.y()) + ", " +
                     ShortestDouble(q.z()) + ", " + ShortestDouble(q.w()) + "]";
    }
  }
  EmitTree(root, 0, &y);

  y += "estimates:\n";
  for (const auto& e : r.estimates) {
    y += "  - {name: " + YamlString(e.name) + ", value: " + ShortestDouble(e.value) +
         ", sigma: " + (e.sigma ? ShortestDouble(*e.sigma) : std::string("null")) + ", unit: " + YamlString(e.unit);
    if (!e.status.empty()) y += ", status: " + YamlString(e.status);
    y += "}\n";
  }
  if (!r.covariance_names.empty()) {
    if (r.covariance.rows() != static_cast<long>(r.covariance_names.size()) || r.covariance.cols() != r.covariance.rows())
      throw std::invalid_argument("ResultToYaml: covariance size does not match its names");
    y += "covariance:\n";
    y += "  names: " + NameList(r.covariance_names) + "\n";
    y += "  matrix:\n" + MatrixRows(r.covariance, 4, false);
    const long n = r.covariance.rows();
    Eigen::MatrixXd corr(n, n);
    for (long i = 0; i < n; ++i)
      for (long j = 0; j < n; ++j) {
        const double d = r.covariance(i, i) * r.covariance(j, j);
        corr(i, j) = d > 0 ? r.covariance(i, j) / std::sqrt(d) : std::numeric_limits<double>::quiet_NaN();
      }
    y += "correlation:\n";
    y += "  names: " + NameList(r.covariance_names) + "\n";
    y += "  matrix:\n" + MatrixRows(corr, 4, true);
  }
  y += "variance_factor: " + ShortestDouble(r.variance_factor) + "\n";
  if (!r.residuals.empty()) {
    y += "residuals:\n";
    for (const auto& [sensor, s] : r.residuals) {
      y += "  " + YamlString(sensor) + ": {count: " + std::to_string(s.count) + ", rms: " + ShortestDouble(s.rms) +
           ", max: " + ShortestDouble(s.max) + ", outliers: " + std::to_string(s.outliers) +
           ", unit: " + YamlString(s.unit) + ", normalized_rms: " + ShortestDouble(s.normalized_rms) + "}\n";
    }
  }
  if (r.solver && !r.solver.IsNull()) {
    YAML::Node m;
    m["solver"] = r.solver;
    y += EmitNode(m);
  }
  if (r.extra && !r.extra.IsNull()) {
    if (!r.extra.IsMap()) throw std::invalid_argument("ResultToYaml: Result::extra must be a map");
    for (auto it = r.extra.begin(); it != r.extra.end(); ++it) {
      const std::string k = it->first.as<std::string>();
      if (kReservedKeys.count(k) || root.children.count(k))
        throw std::invalid_argument("ResultToYaml: extra key '" + k + "' clashes with a key of result.yaml");
      YAML::Node m;
      m[k] = it->second;
      y += EmitNode(m);
    }
  }
  return y;
}

void WriteResult(const Result& result, const std::string& path) { WriteFileAtomic(path, ResultToYaml(result)); }

namespace {

// A finite double from a raw node, or an InputError naming file, line and key.
double RawDouble(const YamlMap& m, const YAML::Node& n, const std::string& key) {
  const std::string where = "line " + std::to_string(n.Mark().line + 1) + ", key " + key;
  if (!n.IsScalar()) throw InputError(m.file(), where, "expected a number");
  double v;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    throw InputError(m.file(), where, "expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v)) throw InputError(m.file(), where, "value is not finite ('" + n.Scalar() + "')");
  return v;
}

bool IsDerivedKey(const std::string& k, const std::set<std::string>& groups) {
  return groups.count(k) || k == "conventions" || k == "correlation" || k == "camera" || k == "imu" ||
         k == "gravity" || k == "clock" || k.rfind("T_", 0) == 0;
}

}  // namespace

namespace {

// The name of one entry of a list of scalars: non-empty and not yet in *seen (`what`: the entry, for messages).
std::string UniqueName(const YamlMap& e, const std::string& what, std::set<std::string>* seen) {
  const std::string name = e.GetString("name");
  if (name.empty()) e.Fail("name", "empty " + what + " name");
  if (!seen->insert(name).second) e.Fail("name", "duplicate " + what + " '" + name + "'");
  return name;
}

}  // namespace

Result ReadResult(const std::string& path) {
  const YamlMap root = YamlMap::LoadFile(path);
  Result r;
  r.format = root.GetString("format");
  if (r.format != "rigcal-result-1")
    root.Fail("format", "expected 'rigcal-result-1', got '" + r.format + "' (not a rigcal result file)");
  r.method = root.GetString("method");
  if (r.method.empty()) root.Fail("method", "empty method");
  r.dataset = root.GetString("dataset", "");

  std::set<std::string> groups;
  std::set<std::string> seen;
  for (const YamlMap& e : root.GetMapList("estimates")) {
    Estimate est;
    est.name = UniqueName(e, "estimate", &seen);
    est.value = e.GetDouble("value");
    if (e.Has("sigma")) {
      est.sigma = e.GetDouble("sigma");
      if (*est.sigma < 0) e.Fail("sigma", "negative sigma");
    } else {
      e.Ignore("sigma");
    }
    est.unit = e.GetString("unit", "");
    est.status = e.GetString("status", "");
    groups.insert(FirstSegment(est.name));
    r.estimates.push_back(est);
  }

  if (auto cov = root.GetOptionalMap("covariance")) {
    r.covariance_names = cov->GetStringList("names");
    std::set<std::string> cov_seen;
    for (const auto& n : r.covariance_names) {
      if (!cov_seen.insert(n).second) cov->Fail("names", "duplicate name '" + n + "'");
      if (!seen.count(n)) cov->Fail("names", "'" + n + "' is not one of the estimates");
    }
    const YAML::Node mat = cov->Raw("matrix");
    const std::string key = "covariance.matrix";
    if (!mat || !mat.IsSequence()) cov->Fail("matrix", "expected a list of rows");
    const size_t n = r.covariance_names.size();
    if (mat.size() != n)
      cov->Fail("matrix", "has " + std::to_string(mat.size()) + " rows but names has " + std::to_string(n) + " entries");
    r.covariance.resize(n, n);
    for (size_t i = 0; i < n; ++i) {
      const YAML::Node row = mat[i];
      const std::string rk = key + "[" + std::to_string(i) + "]";
      if (!row.IsSequence() || row.size() != n)
        throw InputError(path, "line " + std::to_string(row.Mark().line + 1) + ", key " + rk,
                         "expected a row of " + std::to_string(n) + " numbers");
      for (size_t j = 0; j < n; ++j) r.covariance(i, j) = RawDouble(*cov, row[j], rk + "[" + std::to_string(j) + "]");
    }
  }

  r.variance_factor = root.GetDouble("variance_factor", 0.0);
  if (auto res = root.GetOptionalMap("residuals")) {
    for (const std::string& sensor : res->Keys()) {
      const YamlMap s = res->GetMap(sensor);
      SensorResiduals sr;
      sr.count = static_cast<long>(s.GetInt64("count"));
      sr.rms = s.GetDouble("rms");
      sr.max = s.GetDouble("max");
      sr.outliers = static_cast<long>(s.GetInt64("outliers", 0));
      sr.unit = s.GetString("unit", "");
      sr.normalized_rms = s.GetDouble("normalized_rms", 0.0);
      r.residuals[sensor] = sr;
    }
  }
  // An absent key must not leave an invalid (zombie) node behind.
  if (root.Has("solver")) r.solver = YAML::Clone(root.Raw("solver"));
  else root.Ignore("solver");

  YAML::Node extra(YAML::NodeType::Map);
  bool any_extra = false;
  for (const std::string& k : root.Keys()) {
    if (kReservedKeys.count(k) || IsDerivedKey(k, groups)) {
      root.Ignore(k);
      continue;
    }
    extra[k] = YAML::Clone(root.Raw(k));
    any_extra = true;
  }
  if (any_extra) r.extra = extra;
  root.Finish();
  return r;
}

std::string TruthToYaml(const std::vector<TruthValue>& truth) {
  std::string y = "# ground truth of a simulated dataset (names: DESIGN.md; rotations: rotation vector of R_a_b, rad)\n";
  y += "format: rigcal-truth-1\ntruth:\n";
  for (const auto& t : truth)
    y += "  - {name: " + YamlString(t.name) + ", value: " + ShortestDouble(t.value) + ", unit: " + YamlString(t.unit) +
         "}\n";
  return y;
}

std::vector<TruthValue> ReadTruth(const std::string& path) {
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format != "rigcal-truth-1") root.Fail("format", "expected 'rigcal-truth-1', got '" + format + "'");
  std::vector<TruthValue> out;
  std::set<std::string> seen;
  for (const YamlMap& e : root.GetMapList("truth")) {
    TruthValue t;
    t.name = UniqueName(e, "truth value", &seen);
    t.value = e.GetDouble("value");
    t.unit = e.GetString("unit", "");
    out.push_back(t);
  }
  root.Finish();
  return out;
}

}  // namespace rigcal
