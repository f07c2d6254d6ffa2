// Helpers of the static-problem and solver tests: temporary folders, running the rigcal binary, estimates by name.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "rigcal/core/pose.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/static_problems.h"

namespace rigcal_test {

inline std::string SharedData(const std::string& folder) { return std::string(RIGCAL_SHARED_DATA_DIR) + "/" + folder; }

// A fresh empty folder under the test temp dir.
inline std::string FreshDir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / ("rigcal_static_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

inline std::string WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

// Exit status of `rigcal ARGS` (output discarded).
inline int RunRigcal(const std::string& args) {
  const std::string cmd = std::string(RIGCAL_BINARY) + " " + args + " > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline const rigcal::Estimate& Get(const rigcal::Result& r, const std::string& name) {
  const rigcal::Estimate* e = r.Find(name);
  if (!e) throw std::runtime_error("no estimate " + name);
  return *e;
}

inline double Value(const rigcal::Result& r, const std::string& name) { return Get(r, name).value; }

// The estimate's sigma, -1 when it has none (held or fixed).
inline double Sigma(const rigcal::Result& r, const std::string& name) {
  const auto& e = Get(r, name);
  return e.sigma ? *e.sigma : -1.0;
}

inline rigcal::Pose PoseOf(const rigcal::Result& r, const std::string& pre) {
  return rigcal::Pose::FromRotVec(
      Eigen::Vector3d(Get(r, pre + ".rx").value, Get(r, pre + ".ry").value, Get(r, pre + ".rz").value),
      Eigen::Vector3d(Get(r, pre + ".tx").value, Get(r, pre + ".ty").value, Get(r, pre + ".tz").value));
}

}  // namespace rigcal_test
