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

#include <yaml-cpp/yaml.h>

#include "joint_truth_util.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using joint_truth::Chi2;

std::string Fresh(const std::string& name) { return joint_truth::Fresh("rigcal_stereo_joint_", name); }
// `log`: the file stderr goes to, one per test (ctest -j runs this file's tests side by side).
int RunCmd(const std::string& args, std::string* said = nullptr, const std::string& log = "log.txt") {
  return joint_truth::RunCmd(args, Fresh(log), said);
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

  const std::map<std::string, double> err = joint_truth::Errors(r, data + "/ground_truth.yaml");
  for (const char* n : {"cam1.camera.fx", "cam1.camera.fy", "cam1.camera.cx", "cam1.camera.cy", "cam1.camera.k1",
                        "T_cam0_cam1.tx", "T_cam0_cam1.ty", "T_cam0_cam1.tz", "T_cam0_cam1.rx", "T_cam0_cam1.ry",
                        "T_cam0_cam1.rz", "T_tool_cam.tx", "T_cam_imu.tz", "clock.offset"})
    EXPECT_TRUE(err.count(n)) << n << " not estimated with a sigma";
  int n = 0;
  const double nees = joint_truth::CheckSigmasAndNees(r, err, &n);
  ASSERT_GE(n, 60);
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

// Two cameras of different noise (camera 1's corners at 0.6 px, camera 0's at 0.3; the simulation's
// more_cameras[0].corner_noise), solved as shipped: the variance components give each camera its own pixel noise
// (result.yaml variance_components.groups: corners and cam1.corners, each within 2 % of the truth; its standard error
// here is 0.2 %), and with each camera weighted by its own noise every estimate is within 4.5 sigma and the NEES
// within its bounds. (One noise for both cameras, as before, would weigh camera 1's corners as camera 0's.)
TEST(StereoJoint, CamerasOfDifferentNoiseGetEachItsOwnPixelNoise) {
  const std::string data = Fresh("noisy_data"), out = Fresh("noisy_out"), cfg = Fresh("noisy_sim.yaml");
  std::ifstream in(std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny_stereo.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string latency = "    camera_latency: 0.0";
  const size_t at = text.find(latency);
  ASSERT_NE(at, std::string::npos);
  text.insert(at, "    corner_noise: 0.6\n");
  std::ofstream(cfg) << text;
  std::string said;
  ASSERT_EQ(RunCmd("simulate " + cfg + " --out " + data + " --quiet", &said, "noisy_log.txt"), 0) << said;
  ASSERT_EQ(RunCmd("solve " + data + "/problem.yaml --out " + out + " --quiet", &said, "noisy_log.txt"), 0) << said;
  const Result r = ReadResult(out + "/result.yaml");
  const YAML::Node groups = r.extra["variance_components"]["groups"];
  ASSERT_TRUE(groups["corners"] && groups["cam1.corners"]);
  const double px0 = groups["corners"]["estimated"].as<double>(), px1 = groups["cam1.corners"]["estimated"].as<double>();
  std::printf("stereo joint, cameras at 0.3 / 0.6 px: estimated %.4f / %.4f px\n", px0, px1);
  EXPECT_NEAR(px0, 0.3, 0.006);
  EXPECT_NEAR(px1, 0.6, 0.012);
  EXPECT_EQ(groups["cam1.corners"]["unit"].as<std::string>(), "px");
  const std::map<std::string, double> err = joint_truth::Errors(r, data + "/ground_truth.yaml");
  int n = 0;
  const double nees = joint_truth::CheckSigmasAndNees(r, err, &n);
  ASSERT_GE(n, 60);
  std::printf("stereo joint, cameras at 0.3 / 0.6 px: NEES %.2f for %d estimates (0.1 %% / 99.9 %% bounds %.1f / %.1f)\n",
              nees, n, Chi2(n, -3.09), Chi2(n, 3.09));
  EXPECT_LT(nees, Chi2(n, 3.09));
  EXPECT_GT(nees, Chi2(n, -3.09)) << "sigmas far too large?";
}

}  // namespace
}  // namespace rigcal
