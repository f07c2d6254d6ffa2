// Shared by the joint tests that run the real commands on a simulated dataset and compare the result with
// ground_truth.yaml (eye_to_hand_joint_test, stereo_joint_test): a fresh temporary path, a command's exit status and
// output, the errors of every estimate with a truth and a sigma, and their NEES against the result's covariance.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "rigcal/core/lie.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace joint_truth {

// testing::TempDir()/<prefix><name>, removed first.
inline std::string Fresh(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / (prefix + name);
  std::filesystem::remove_all(p);
  return p.string();
}

// Exit status of `rigcal ARGS`; its stdout and stderr in *said (through the file `log`).
inline int RunCmd(const std::string& args, const std::string& log, std::string* said = nullptr) {
  const int rc = std::system((std::string(RIGCAL_BINARY) + " " + args + " > " + log + " 2>&1").c_str());
  if (said) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    *said = ss.str();
  }
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// Chi-square quantile by Wilson and Hilferty (z = 3.090: 99.9 %; -3.090: 0.1 %), within 0.5 % for n >= 20.
inline double Chi2(int n, double z) {
  const double a = 2.0 / (9.0 * n);
  return n * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

// Errors truth - estimate of every estimate with a sigma and a truth (gravity.z left out: gravity has 2 dof);
// rotations as Log(R_true R_est^T) per pose (the covariance's tangent).
inline std::map<std::string, double> Errors(const Result& r, const std::string& truth_file) {
  std::map<std::string, double> truth;
  for (const TruthValue& t : ReadTruth(truth_file)) truth[t.name] = t.value;
  std::map<std::string, double> err;
  for (const Estimate& e : r.estimates) {
    if (!e.sigma || !truth.count(e.name) || e.name == "gravity.z") continue;
    const std::string comp = e.name.substr(e.name.rfind('.') + 1), grp = e.name.substr(0, e.name.rfind('.'));
    if (grp.rfind("T_", 0) == 0 && comp[0] == 'r') {
      Eigen::Vector3d rt, re;
      for (int k = 0; k < 3; ++k) {
        const std::string n = grp + ".r" + "xyz"[k];
        rt[k] = truth.at(n);
        re[k] = r.Find(n)->value;
      }
      err[e.name] = RotationErrorLeft(ExpQ(rt), ExpQ(re))[comp[1] - 'x'];
    } else {
      err[e.name] = truth.at(e.name) - e.value;
    }
  }
  return err;
}

// Prints each error with its sigma and z, expects every |error| < 4.5 sigma, and returns the NEES of all of them
// with the result's covariance (0 with a test failure when a name is missing from it).
inline double CheckSigmasAndNees(const Result& r, const std::map<std::string, double>& err, int* n_out) {
  std::vector<std::string> names;
  for (const auto& [n, e] : err) {
    const double s = *r.Find(n)->sigma;
    std::printf("%-26s error %+.3e  sigma %.3e  z %+.2f\n", n.c_str(), e, s, e / s);
    EXPECT_LT(std::abs(e), 4.5 * s) << n;
    names.push_back(n);
  }
  const int n = static_cast<int>(names.size());
  *n_out = n;
  std::vector<int> idx;
  for (const std::string& nm : names) {
    const auto it = std::find(r.covariance_names.begin(), r.covariance_names.end(), nm);
    EXPECT_TRUE(it != r.covariance_names.end()) << nm << " not in the covariance";
    if (it == r.covariance_names.end()) return 0;
    idx.push_back(static_cast<int>(it - r.covariance_names.begin()));
  }
  Eigen::VectorXd e(n);
  Eigen::MatrixXd P(n, n);
  for (int a = 0; a < n; ++a) {
    e[a] = err.at(names[a]);
    for (int b = 0; b < n; ++b) P(a, b) = r.covariance(idx[a], idx[b]);
  }
  return e.dot(P.ldlt().solve(e));
}

}  // namespace joint_truth
}  // namespace rigcal
