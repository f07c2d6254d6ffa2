#include "rigcal/core/yaml_reader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "rigcal/core/error.h"

namespace rigcal {

struct YamlMap::Shared {
  // Every map handed out, with the keys read from it, for Finish().
  std::map<std::string, std::set<std::string>> read;  // prefix -> keys read
  std::map<std::string, YAML::Node> maps;             // prefix -> node
};

YamlMap::YamlMap(std::shared_ptr<Shared> shared, YAML::Node node, std::string file, std::string prefix)
    : shared_(std::move(shared)), node_(node), file_(std::move(file)), prefix_(std::move(prefix)) {
  shared_->maps[prefix_] = node_;
  shared_->read[prefix_];
}

static YamlMap ParseRoot(const std::string& text, const std::string& name);

// Every mapping key must be a plain scalar (a name): YAML allows a sequence or a mapping as a key ("? [a, b]: 1",
// "{...}: 1"), which no rigcal file has; rejected here, once, so that no reader meets one (found by fuzzing:
// the key's conversion to a string threw a yaml-cpp exception instead of an InputError).
// `visited` bounds the walk: aliases of aliases expand exponentially ("billion laughs").
static void RequireScalarKeys(const YAML::Node& node, const std::string& name, int depth, long* visited) {
  const std::string at = "line " + std::to_string(node.Mark().line + 1);
  if (depth > 64) throw InputError(name, at, "nested more than 64 levels");
  if (++*visited > 1000000) throw InputError(name, at, "more than a million values (aliases of aliases?)");
  if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar())
        throw InputError(name, "line " + std::to_string(it->first.Mark().line + 1),
                         "a key that is not a name (a sequence or mapping used as a key)");
      RequireScalarKeys(it->second, name, depth + 1, visited);
    }
  } else if (node.IsSequence()) {
    for (const auto& e : node) RequireScalarKeys(e, name, depth + 1, visited);
  }
}

YamlMap YamlMap::LoadFile(const std::string& path) {
  // Checked before opening: opening a FIFO for reading blocks until a writer comes; a folder opens but reads empty.
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::is_directory(st)) throw InputError(path, "", "is a folder, not a YAML file");
  if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw InputError(path, "", "not a regular file (a FIFO, socket or device), not a YAML file");
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open file (missing or unreadable)");
  std::stringstream ss;
  ss << in.rdbuf();
  return LoadString(ss.str(), path);
}

YamlMap YamlMap::LoadString(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(name, "line " + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
  if (root.IsNull()) throw InputError(name, "", "the file is empty (expected a YAML mapping at the top level)");
  if (!root.IsMap()) throw InputError(name, "", "expected a YAML mapping at the top level");
  long visited = 0;
  RequireScalarKeys(root, name, 0, &visited);
  return YamlMap(std::make_shared<Shared>(), root, name, "");
}

std::string YamlMap::FullKey(const std::string& key) const {
  if (prefix_.empty()) return key;
  if (key.empty()) return prefix_;
  return prefix_ + "." + key;
}

int YamlMap::Line(const std::string& key) const {
  if (!key.empty()) {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      if (it->first.as<std::string>() == key) return it->first.Mark().line + 1;
    }
  }
  const int l = node_.Mark().line;
  return l >= 0 ? l + 1 : 0;
}

std::string YamlMap::Where(const std::string& key) const {
  std::string w;
  const int line = Line(key);
  if (line > 0) w = "line " + std::to_string(line);
  const std::string fk = FullKey(key);
  if (!fk.empty()) w += (w.empty() ? "" : ", ") + std::string("key ") + fk;
  return w;
}

void YamlMap::Fail(const std::string& key, const std::string& what) const { throw InputError(file_, Where(key), what); }

bool YamlMap::Has(const std::string& key) const {
  const YAML::Node n = node_[key];
  return n && !n.IsNull();
}

std::vector<std::string> YamlMap::Keys() const {
  std::vector<std::string> keys;
  for (auto it = node_.begin(); it != node_.end(); ++it) keys.push_back(it->first.as<std::string>());
  return keys;
}

YAML::Node YamlMap::Find(const std::string& key) const {
  shared_->read[prefix_].insert(key);
  return node_[key];
}

YAML::Node YamlMap::Need(const std::string& key) const {
  YAML::Node n = Find(key);
  if (!n || n.IsNull()) Fail(key, "missing required key");
  return n;
}

static double ToDouble(const YamlMap& m, const std::string& key, const YAML::Node& n) {
  if (!n.IsScalar()) m.Fail(key, "expected a number");
  double v;
  const std::string s = n.Scalar();
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    m.Fail(key, "expected a number, got '" + s + "'");
  }
  if (!std::isfinite(v)) m.Fail(key, "value is not finite ('" + s + "')");
  return v;
}

static int64_t ToInt64(const YamlMap& m, const std::string& key, const YAML::Node& n) {
  if (!n.IsScalar()) m.Fail(key, "expected an integer");
  try {
    return n.as<int64_t>();
  } catch (const YAML::Exception&) {
    m.Fail(key, "expected an integer, got '" + n.Scalar() + "'");
  }
}

double YamlMap::GetDouble(const std::string& key) const { return ToDouble(*this, key, Need(key)); }
int64_t YamlMap::GetInt64(const std::string& key) const { return ToInt64(*this, key, Need(key)); }
int YamlMap::GetInt(const std::string& key) const {
  const int64_t v = GetInt64(key);
  if (v < INT32_MIN || v > INT32_MAX) Fail(key, "integer out of range");
  return static_cast<int>(v);
}
bool YamlMap::GetBool(const std::string& key) const {
  const YAML::Node n = Need(key);
  try {
    if (!n.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    Fail(key, "expected true or false");
  }
}
std::string YamlMap::GetString(const std::string& key) const {
  const YAML::Node n = Need(key);
  if (!n.IsScalar()) Fail(key, "expected a string");
  return n.Scalar();
}

Eigen::VectorXd YamlMap::GetVector(const std::string& key, int size) const {
  const YAML::Node n = Need(key);
  if (!n.IsSequence()) Fail(key, "expected a list of numbers");
  if (size >= 0 && static_cast<int>(n.size()) != size)
    Fail(key, "expected " + std::to_string(size) + " numbers, got " + std::to_string(n.size()));
  Eigen::VectorXd v(n.size());
  for (size_t i = 0; i < n.size(); ++i) v[i] = ToDouble(*this, key, n[i]);
  return v;
}

std::vector<std::string> YamlMap::GetStringList(const std::string& key) const {
  const YAML::Node n = Need(key);
  if (!n.IsSequence()) Fail(key, "expected a list of strings");
  std::vector<std::string> out;
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) Fail(key, "expected a list of strings");
    out.push_back(n[i].Scalar());
  }
  return out;
}

YamlMap YamlMap::GetMap(const std::string& key) const {
  const YAML::Node n = Need(key);
  if (!n.IsMap()) Fail(key, "expected a mapping");
  return YamlMap(shared_, n, file_, FullKey(key));
}

std::vector<YamlMap> YamlMap::GetMapList(const std::string& key) const {
  const YAML::Node n = Need(key);
  if (!n.IsSequence()) Fail(key, "expected a list");
  std::vector<YamlMap> out;
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string fk = FullKey(key) + "[" + std::to_string(i) + "]";
    if (!n[i].IsMap()) throw InputError(file_, "line " + std::to_string(n[i].Mark().line + 1) + ", key " + fk, "expected a mapping");
    out.push_back(YamlMap(shared_, n[i], file_, fk));
  }
  return out;
}

double YamlMap::GetDouble(const std::string& key, double def) const { return Has(key) ? GetDouble(key) : (Find(key), def); }
int YamlMap::GetInt(const std::string& key, int def) const { return Has(key) ? GetInt(key) : (Find(key), def); }
int64_t YamlMap::GetInt64(const std::string& key, int64_t def) const { return Has(key) ? GetInt64(key) : (Find(key), def); }
bool YamlMap::GetBool(const std::string& key, bool def) const { return Has(key) ? GetBool(key) : (Find(key), def); }
std::string YamlMap::GetString(const std::string& key, const std::string& def) const {
  return Has(key) ? GetString(key) : (Find(key), def);
}
Eigen::VectorXd YamlMap::GetVector(const std::string& key, const Eigen::VectorXd& def) const {
  return Has(key) ? GetVector(key, static_cast<int>(def.size())) : (Find(key), def);
}
std::optional<YamlMap> YamlMap::GetOptionalMap(const std::string& key) const {
  if (!Has(key)) {
    Find(key);
    return std::nullopt;
  }
  return GetMap(key);
}

std::string YamlMap::GetEnum(const std::string& key, const std::vector<std::string>& allowed, const std::string& def) const {
  const std::string v = GetString(key, def);
  for (const auto& a : allowed)
    if (a == v) return v;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  Fail(key, "'" + v + "' is not one of: " + list);
}

void YamlMap::Ignore(const std::string& key) const { Find(key); }

YAML::Node YamlMap::Raw(const std::string& key) const { return Find(key); }

void YamlMap::Finish() const {
  for (const auto& [prefix, node] : shared_->maps) {
    if (!prefix_.empty() && prefix.rfind(prefix_, 0) != 0) continue;  // only this map and its children
    const auto& read = shared_->read[prefix];
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string key = it->first.as<std::string>();
      if (!read.count(key)) {
        const std::string fk = prefix.empty() ? key : prefix + "." + key;
        throw InputError(file_, "line " + std::to_string(it->first.Mark().line + 1) + ", key " + fk, "unknown key");
      }
    }
  }
}

std::string PeekFormat(const std::string& path) {
  if (path.empty()) return "";
  try {
    const YAML::Node n = YAML::LoadFile(path);
    if (!n.IsMap() || !n["format"] || !n["format"].IsScalar()) return "";
    return n["format"].as<std::string>();
  } catch (const std::exception&) {
    return "";
  }
}

Pose GetPoseKey(const YamlMap& m, const std::string& key) {
  const Eigen::VectorXd v = m.GetVector(key, 6);
  return Pose::FromRotVec(v.tail<3>(), v.head<3>());
}

}  // namespace rigcal
