// Strict YAML access for every configuration and dataset file.
//
// Every value read names its file, line and dotted key in an InputError when it
// is missing, of the wrong type or not finite; Finish() rejects every key that
// was never read (unknown keys), so a typo never passes silently.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "rigcal/core/pose.h"

namespace rigcal {

class YamlMap {
 public:
  // Parses `path`; throws InputError (file and line) on a missing file or bad YAML.
  static YamlMap LoadFile(const std::string& path);
  // Parses text (for tests and embedded defaults); `name` stands for the file.
  static YamlMap LoadString(const std::string& text, const std::string& name);

  bool Has(const std::string& key) const;
  const std::string& file() const { return file_; }
  const std::string& prefix() const { return prefix_; }
  std::vector<std::string> Keys() const;

  // Required values.
  double GetDouble(const std::string& key) const;
  int GetInt(const std::string& key) const;
  int64_t GetInt64(const std::string& key) const;
  bool GetBool(const std::string& key) const;
  std::string GetString(const std::string& key) const;
  Eigen::VectorXd GetVector(const std::string& key, int size = -1) const;  // size -1: any
  std::vector<std::string> GetStringList(const std::string& key) const;
  YamlMap GetMap(const std::string& key) const;
  std::vector<YamlMap> GetMapList(const std::string& key) const;

  // Optional values: the default when the key is absent (or null).
  double GetDouble(const std::string& key, double def) const;
  int GetInt(const std::string& key, int def) const;
  int64_t GetInt64(const std::string& key, int64_t def) const;
  bool GetBool(const std::string& key, bool def) const;
  std::string GetString(const std::string& key, const std::string& def) const;
  Eigen::VectorXd GetVector(const std::string& key, const Eigen::VectorXd& def) const;
  std::optional<YamlMap> GetOptionalMap(const std::string& key) const;

  // A value that must be one of `allowed`.
  std::string GetEnum(const std::string& key, const std::vector<std::string>& allowed, const std::string& def) const;

  // Marks a key as known without reading it (e.g. a comment-like field).
  void Ignore(const std::string& key) const;

  // Throws InputError naming the first key of this map (and, recursively, of
  // every sub-map obtained from it) that was never read.
  void Finish() const;

  // Raw node access for free-form content; marks the key as read.
  YAML::Node Raw(const std::string& key) const;

  // "file: line N, key a.b" for messages about this map or one of its keys.
  std::string Where(const std::string& key = "") const;
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;

 private:
  struct Shared;
  YamlMap(std::shared_ptr<Shared> shared, YAML::Node node, std::string file, std::string prefix);
  YAML::Node Need(const std::string& key) const;
  YAML::Node Find(const std::string& key) const;
  std::string FullKey(const std::string& key) const;
  int Line(const std::string& key) const;

  std::shared_ptr<Shared> shared_;
  YAML::Node node_;
  std::string file_;
  std::string prefix_;
};

// A pose T_a_b from `key` of `m` as [tx, ty, tz, rx, ry, rz] (m; rotation vector of R_a_b, rad); InputError with
// the file, line and key otherwise.
Pose GetPoseKey(const YamlMap& m, const std::string& key);

// The top-level `format:` of a configuration file, "" when the file cannot be read or has none (for choosing the
// reader; the chosen reader then reports any problem with file, line and key).
std::string PeekFormat(const std::string& path);

}  // namespace rigcal
