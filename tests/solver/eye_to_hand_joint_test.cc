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

#include "joint_truth_util.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using joint_truth::Chi2;

std::string Fresh(const std::string& name) { return joint_truth::Fresh("rigcal_e2h_joint_", name); }
int RunCmd(const std::string& args, std::string* said = nullptr) {
  return joint_truth::RunCmd(args, Fresh("log.txt"), said);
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

  const std::map<std::string, double> err = joint_truth::Errors(r, data + "/ground_truth.yaml");
  for (const char* pre : {"T_base_cam", "T_tool_target", "T_target_imu"})
    for (const char* c : {".tx", ".ty", ".tz", ".rx", ".ry", ".rz"})
      EXPECT_TRUE(err.count(std::string(pre) + c)) << pre << c << " not estimated with a sigma";
  int n = 0;
  const double nees = joint_truth::CheckSigmasAndNees(r, err, &n);
  ASSERT_GE(n, 45);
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
