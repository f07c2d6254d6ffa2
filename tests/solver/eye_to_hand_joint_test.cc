// The joint problem on an eye-to-hand rig (the camera fixed in the base, the board and the IMU on the tool), end to
// end through the commands a user types: `rigcal simulate configs/sim/eye_to_hand_tiny.yaml`, then `rigcal solve`
// without --config (the dataset's rig: eye_to_hand with continuous robot poses, images and an IMU chooses the joint
// problem and configs/joint.yaml as shipped). The truth comes from ground_truth.yaml, which the solver never reads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "rigcal/core/lie.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

std::string Fresh(const std::string& name) {
  const fs::path p = fs::path(testing::TempDir()) / ("rigcal_e2h_joint_" + name);
  fs::remove_all(p);
  return p.string();
}

// Exit status of `rigcal ARGS`; its stdout and stderr in *said.
int RunCmd(const std::string& args, std::string* said = nullptr) {
  const std::string log = Fresh("log.txt");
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
double Chi2(int n, double z) {
  const double a = 2.0 / (9.0 * n);
  return n * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

TEST(EyeToHandJoint, SimulatedAndSolvedThroughTheCommandsRecoversTheTruthWithinItsSigmas) {
  const std::string data = Fresh("data"), out = Fresh("out");
  ASSERT_EQ(RunCmd("simulate " + std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/eye_to_hand_tiny.yaml --out " + data +
                " --quiet"),
            0);
  std::string said;
  ASSERT_EQ(RunCmd("solve " + data + "/problem.yaml --out " + out, &said), 0) << said;
  EXPECT_NE(said.find("solving the joint problem with"), std::string::npos) << said;
  const Result r = ReadResult(out + "/result.yaml");
  EXPECT_EQ(r.method, "joint");
  EXPECT_EQ(r.extra["rig"]["rig"].as<std::string>(), "eye_to_hand");
  for (const char* absent : {"T_tool_cam.tx", "T_base_target.tx", "T_cam_imu.tx"})
    EXPECT_EQ(r.Find(absent), nullptr) << absent << ": an eye-in-hand name in an eye-to-hand result";

  std::map<std::string, double> truth;
  for (const TruthValue& t : ReadTruth(data + "/ground_truth.yaml")) truth[t.name] = t.value;
  // Errors truth - estimate; rotations as Log(R_true R_est^T) per pose (the covariance's tangent).
  std::map<std::string, double> err;
  for (const Estimate& e : r.estimates) {
    if (!e.sigma || !truth.count(e.name) || e.name == "gravity.z") continue;  // gravity has 2 dof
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
  for (const char* pre : {"T_base_cam", "T_tool_target", "T_target_imu"})
    for (const char* c : {".tx", ".ty", ".tz", ".rx", ".ry", ".rz"})
      EXPECT_TRUE(err.count(std::string(pre) + c)) << pre << c << " not estimated with a sigma";
  std::vector<std::string> names;
  for (const auto& [n, e] : err) {
    const double s = *r.Find(n)->sigma;
    std::printf("%-22s error %+.3e  sigma %.3e  z %+.2f\n", n.c_str(), e, s, e / s);
    EXPECT_LT(std::abs(e), 4.5 * s) << n;
    names.push_back(n);
  }
  const int n = static_cast<int>(names.size());
  ASSERT_GE(n, 45);
  std::vector<int> idx;
  for (const std::string& nm : names) {
    const auto it = std::find(r.covariance_names.begin(), r.covariance_names.end(), nm);
    ASSERT_TRUE(it != r.covariance_names.end()) << nm << " not in the covariance";
    idx.push_back(static_cast<int>(it - r.covariance_names.begin()));
  }
  Eigen::VectorXd e(n);
  Eigen::MatrixXd P(n, n);
  for (int a = 0; a < n; ++a) {
    e[a] = err.at(names[a]);
    for (int b = 0; b < n; ++b) P(a, b) = r.covariance(idx[a], idx[b]);
  }
  const double nees = e.dot(P.ldlt().solve(e));
  std::printf("eye-to-hand joint: NEES %.2f for %d estimates (0.1 %% / 99.9 %% bounds %.1f / %.1f)\n", nees, n,
              Chi2(n, -3.09), Chi2(n, 3.09));
  EXPECT_LT(nees, Chi2(n, 3.09));
  EXPECT_GT(nees, Chi2(n, -3.09)) << "sigmas far too large?";
  // What an eye-to-hand user needs most, in absolute terms.
  for (const char* c : {"T_base_cam.tx", "T_base_cam.ty", "T_base_cam.tz"}) EXPECT_LT(std::abs(err.at(c)), 2e-3) << c;
  for (const char* c : {"T_target_imu.tx", "T_target_imu.ty", "T_target_imu.tz"})
    EXPECT_LT(std::abs(err.at(c)), 5e-3) << c;
  EXPECT_LT(std::abs(err.at("clock.offset")), 0.5e-3);

  // The camera's pose in the base goes to ROS as a static transform from base_link.
  ASSERT_EQ(RunCmd("export " + out + "/result.yaml --format ros-tf --out " + out + "/tf.txt", &said), 0) << said;
  std::ifstream tf(out + "/tf.txt");
  std::stringstream tfs;
  tfs << tf.rdbuf();
  EXPECT_NE(tfs.str().find("T_base_cam"), std::string::npos);
  EXPECT_NE(tfs.str().find("base_link"), std::string::npos);
  // The stepwise protocol is an eye-in-hand one: refused, naming the key, nothing written.
  const std::string sw = Fresh("stepwise");
  EXPECT_EQ(RunCmd("stepwise " + data + "/problem.yaml --out " + sw, &said), 2);
  EXPECT_NE(said.find("rig"), std::string::npos) << said;
  EXPECT_FALSE(fs::exists(sw));
}

}  // namespace
}  // namespace rigcal
