// rigcal stepwise + compare on the simulator's short seed experiment (skipped when absent).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include "rigcal/core/lie.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

bool Exists(const std::string& p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0;
}

int Shell(const std::string& cmd) {
  const int s = std::system((cmd + " > /dev/null 2>&1").c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

double Truth(const std::vector<TruthValue>& t, const std::string& name) {
  for (const auto& v : t)
    if (v.name == name) return v.value;
  ADD_FAILURE() << "no truth for " << name;
  return 0;
}

TEST(StepwiseEndToEnd, SeedShortExperimentShowsTheProtocolsKnownWeaknesses) {
  const std::string config = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_short.yaml";
  const std::string bin = RIGCAL_BINARY;
  if (!Exists(config)) GTEST_SKIP() << "simulator config " << config << " not present yet";
  const std::string dir = testing::TempDir() + "/rigcal_stepwise_e2e";
  Shell("rm -rf " + dir);
  ASSERT_EQ(Shell(bin + " simulate " + config + " --out " + dir + "/problem"), 0);
  ASSERT_EQ(Shell(bin + " stepwise " + dir + "/problem/problem.yaml --quiet --config " + RIGCAL_SOURCE_DIR +
                "/configs/stepwise.yaml --out " + dir + "/stepwise"),
            0);
  const Result r = ReadResult(dir + "/stepwise/result.yaml");
  const auto truth = ReadTruth(dir + "/problem/ground_truth.yaml");
  EXPECT_EQ(r.method, "stepwise");
  auto val = [&](const std::string& n) {
    const Estimate* e = r.Find(n);
    EXPECT_TRUE(e != nullptr) << n;
    return e ? e->value : 0.0;
  };
  // Lever arm: assumed zero, so its error equals the true lever arm.
  const Eigen::Vector3d lever(val("T_cam_imu.tx"), val("T_cam_imu.ty"), val("T_cam_imu.tz"));
  EXPECT_EQ(lever.norm(), 0.0);
  EXPECT_FALSE(r.Find("T_cam_imu.tz")->sigma.has_value());
  // Clock offset: a few ms from the truth (start and end detection delays, ~0.13 s each, cancel).
  EXPECT_LT(std::abs(val("clock.offset") - Truth(truth, "clock.offset")), 0.02);
  // The seed's rule leaves the IMU axes uncorrected: T_cam_imu rotation = R_tool_cam^T.
  EXPECT_EQ(r.Find("T_cam_imu.rx")->status, "assumed");
  // Target pose: of the order of the marks' 1 cm.
  const double dx = val("T_base_target.tx") - Truth(truth, "T_base_target.tx");
  const double dy = val("T_base_target.ty") - Truth(truth, "T_base_target.ty");
  EXPECT_LT(std::hypot(dx, dy), 0.05);
  // Intrinsics by Zhang's method.
  EXPECT_NEAR(val("camera.fx") / Truth(truth, "camera.fx"), 1.0, 0.01);
  // compare writes both files.
  ASSERT_EQ(Shell(bin + " compare " + dir + "/stepwise/result.yaml " + dir + "/stepwise/result.yaml --truth " + dir +
                "/problem/ground_truth.yaml --out " + dir + "/cmp"),
            0);
  EXPECT_TRUE(Exists(dir + "/cmp/comparison.md"));
  EXPECT_TRUE(Exists(dir + "/cmp/comparison.csv"));
  // Bad configuration: exit 2 and nothing written.
  const std::string bad = dir + "/bad.yaml";
  ASSERT_EQ(Shell("printf 'clock:\\n  cutof: 2\\n' > " + bad), 0);
  EXPECT_EQ(Shell(bin + " stepwise " + dir + "/problem/problem.yaml --config " + bad + " --out " + dir + "/bad_out"), 2);
  EXPECT_FALSE(Exists(dir + "/bad_out"));
}

// A stereo head (configs/sim/seed_protocol_tiny_stereo.yaml: camera 1 12 cm beside camera 0): the protocol with
// each camera's own Zhang step and camera 1's pose in camera 0 from the images both took (steps.h,
// EstimateCameraInCamera0). Camera 1's fx within 1 % of the truth and T_cam0_cam1 within 5 mm / 0.2 deg (a
// baseline: the protocol's Zhang step on 40 images is off by a few pixels); compare's summary has camera 1's rows.
TEST(StepwiseEndToEnd, StereoHeadGetsTheSecondCameraAndItsPoseInCameraZero) {
  const std::string bin = RIGCAL_BINARY;
  const std::string dir = testing::TempDir() + "/rigcal_stepwise_stereo";
  Shell("rm -rf " + dir);
  ASSERT_EQ(Shell(bin + " simulate " + std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny_stereo.yaml" +
                  " --out " + dir + "/problem --quiet"),
            0);
  ASSERT_EQ(Shell(bin + " stepwise " + dir + "/problem/problem.yaml --quiet --out " + dir + "/stepwise"), 0);
  const Result r = ReadResult(dir + "/stepwise/result.yaml");
  const auto truth = ReadTruth(dir + "/problem/ground_truth.yaml");
  for (const char* n : {"cam1.camera.fx", "cam1.camera.k1", "T_cam0_cam1.tx", "T_cam0_cam1.rz"})
    ASSERT_NE(r.Find(n), nullptr) << n;
  EXPECT_NEAR(r.Find("cam1.camera.fx")->value / Truth(truth, "cam1.camera.fx"), 1.0, 0.01);
  Eigen::Vector3d dt, rt, re;
  for (int k = 0; k < 3; ++k) {
    const std::string ax(1, "xyz"[k]);
    dt[k] = r.Find("T_cam0_cam1.t" + ax)->value - Truth(truth, "T_cam0_cam1.t" + ax);
    rt[k] = Truth(truth, "T_cam0_cam1.r" + ax);
    re[k] = r.Find("T_cam0_cam1.r" + ax)->value;
  }
  const double dr = RotationErrorLeft(ExpQ(rt), ExpQ(re)).norm();
  std::printf("stepwise stereo: T_cam0_cam1 %.3f mm / %.4f deg from the truth\n", dt.norm() * 1e3, dr * 180 / M_PI);
  EXPECT_LT(dt.norm(), 5e-3);
  EXPECT_LT(dr, 0.2 * M_PI / 180);
  ASSERT_TRUE(r.Find("T_cam0_cam1.tx")->sigma.has_value());
  ASSERT_EQ(Shell(bin + " compare " + dir + "/stepwise/result.yaml " + dir + "/stepwise/result.yaml --truth " + dir +
                  "/problem/ground_truth.yaml --out " + dir + "/cmp"),
            0);
  std::ifstream md(dir + "/cmp/comparison.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("cam1 in cam0"), std::string::npos);
  EXPECT_NE(text.find("cam1 intrinsics"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
