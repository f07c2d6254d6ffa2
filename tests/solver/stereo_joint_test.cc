// The joint problem on a rig with two cameras (a stereo head on the tool with the IMU; problem.yaml more_cameras:),
// end to end through the commands a user types: `rigcal simulate configs/sim/seed_protocol_tiny_stereo.yaml`, then
// `rigcal solve` without --config (robot poses, images and an IMU choose the joint problem and configs/joint.yaml as
// shipped). The truth comes from ground_truth.yaml, which the solver never reads.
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
  const fs::path p = fs::path(testing::TempDir()) / ("rigcal_stereo_joint_" + name);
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

// Every estimate with a truth within 4.5 sigma, the NEES of all of them within its 0.1 % / 99.9 % bounds, and the
// stereo pose T_cam0_cam1 within 0.25 mm / 0.025 deg: the tiny experiment's sigmas are 0.02-0.05 mm and 0.0005-0.006
// deg, so issue 15's 0.1 mm / 0.01 deg is a 2-sigma bound here; the seed's full experiment with the same rig
// (configs/sim/seed_protocol_stereo.yaml) meets it with sigmas of 0.005-0.013 mm (README, Several cameras).
// Camera 1's corners in residuals_cam1.csv and its statistics in result.yaml.
TEST(StereoJoint, SimulatedStereoRigSolvedThroughTheCommandsRecoversBothCamerasWithinTheirSigmas) {
  const std::string data = Fresh("data"), out = Fresh("out");
  ASSERT_EQ(RunCmd("simulate " + std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny_stereo.yaml --out " +
                   data + " --quiet"),
            0);
  std::string said;
  ASSERT_EQ(RunCmd("solve " + data + "/problem.yaml --out " + out, &said), 0) << said;
  EXPECT_NE(said.find("solving the joint problem with"), std::string::npos) << said;
  EXPECT_NE(said.find("init: camera 1:"), std::string::npos) << said;
  const Result r = ReadResult(out + "/result.yaml");
  EXPECT_EQ(r.method, "joint");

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
  for (const char* n : {"cam1.camera.fx", "cam1.camera.fy", "cam1.camera.cx", "cam1.camera.cy", "cam1.camera.k1",
                        "T_cam0_cam1.tx", "T_cam0_cam1.ty", "T_cam0_cam1.tz", "T_cam0_cam1.rx", "T_cam0_cam1.ry",
                        "T_cam0_cam1.rz", "T_tool_cam.tx", "T_cam_imu.tz", "clock.offset"})
    EXPECT_TRUE(err.count(n)) << n << " not estimated with a sigma";
  std::vector<std::string> names;
  for (const auto& [n, e] : err) {
    const double s = *r.Find(n)->sigma;
    std::printf("%-26s error %+.3e  sigma %.3e  z %+.2f\n", n.c_str(), e, s, e / s);
    EXPECT_LT(std::abs(e), 4.5 * s) << n;
    names.push_back(n);
  }
  const int n = static_cast<int>(names.size());
  ASSERT_GE(n, 60);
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
  std::printf("stereo joint: NEES %.2f for %d estimates (0.1 %% / 99.9 %% bounds %.1f / %.1f)\n", nees, n,
              Chi2(n, -3.09), Chi2(n, 3.09));
  EXPECT_LT(nees, Chi2(n, 3.09));
  EXPECT_GT(nees, Chi2(n, -3.09)) << "sigmas far too large?";
  for (const char* c : {"T_cam0_cam1.tx", "T_cam0_cam1.ty", "T_cam0_cam1.tz"})
    EXPECT_LT(std::abs(err.at(c)), 2.5e-4) << c;
  for (const char* c : {"T_cam0_cam1.rx", "T_cam0_cam1.ry", "T_cam0_cam1.rz"})
    EXPECT_LT(std::abs(err.at(c)), 0.025 * M_PI / 180) << c;
  // Camera 1's residuals beside camera 0's, and its corner statistics in result.yaml.
  ASSERT_TRUE(fs::exists(out + "/residuals_cam1.csv"));
  std::ifstream csv(out + "/residuals_cam1.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "stamp_ns,corner_id,u,v,du,dv");
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_GT(rows, 10000);
  ASSERT_TRUE(r.residuals.count("cam1.camera"));
  EXPECT_NEAR(r.residuals.at("cam1.camera").rms, 0.3, 0.03);
  // Each camera's projection-uncertainty grid (16 x 12 pixels and a header), its summary in result.yaml.
  for (const char* f : {"projection_uncertainty.csv", "projection_uncertainty_cam1.csv"}) {
    std::ifstream grid(out + "/" + f);
    int lines = 0;
    for (std::string line; std::getline(grid, line);) ++lines;
    EXPECT_EQ(lines, 1 + 16 * 12) << f;
  }
  ASSERT_TRUE(r.extra["projection_uncertainty_cam1"]);
  EXPECT_GT(r.extra["projection_uncertainty_cam1"]["centre"].as<double>(), 0.0);
  EXPECT_EQ(r.extra["projection_uncertainty_cam1"]["grid_file"].as<std::string>(), "projection_uncertainty_cam1.csv");
  // The report draws each camera's reprojection plots.
  ASSERT_EQ(RunCmd("report " + out, &said), 0) << said;
  for (const char* f : {"reprojection_scatter.png", "cam1_reprojection_scatter.png", "cam1_hist_camera.png"})
    EXPECT_TRUE(fs::exists(out + "/report/" + f)) << f;
}

}  // namespace
}  // namespace rigcal
