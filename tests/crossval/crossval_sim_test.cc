// The cross-validation on simulated data, where the sigmas are known to be honest: the two halves of a
// recording agree within 3 combined sigma, and leaving one station out of a hand-eye station set gives a
// jackknife sigma near the reported one. And the command end to end.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "rigcal/core/lie.h"
#include "rigcal/crossval/crossval.h"
#include "rigcal/models/camera.h"
#include "rigcal/sim/simulator.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

const std::string kSource = RIGCAL_SOURCE_DIR;

int Rigcal(const std::string& args) {
  const std::string cmd = std::string(RIGCAL_BINARY) + " " + args + " > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// The seed's experiment without single-axis excitations: the time-sync prefix, then 30 s of 6-dof motion, so
// that each half determines every calibration block (a half of the protocol's axis phase would not).
SimConfig HalvesSim() {
  SimConfig c = ParseSimConfig(YamlMap::LoadString(
      "name: crossval_sim\nseed: 3\ntrajectory: {axes: {duration: 0, gap: 0.5}, experiment: {duration: 30}}\n",
      "crossval_sim.yaml"));
  c.quiet = true;
  return c;
}

TEST(Crossval, SimulatedHalvesAgreeWithinThreeCombinedSigma) {
  const Dataset d = Simulate(HalvesSim()).dataset;
  CrossvalOptions o;
  o.quiet = true;
  const CrossvalOutput out = RunCrossval(d, kSource + "/configs/joint.yaml", o);
  // The clock offset of the cut came from the whole recording (the simulation's -3.7 s).
  ASSERT_TRUE(out.full.has_value());
  EXPECT_NEAR(out.clock.offset, -3.7, 1e-4);
  EXPECT_EQ(out.halves_split.cut_robot_ns - out.halves_split.cut_pc_ns, std::llround(out.clock.offset * 1e9));
  ASSERT_GE(out.halves.size(), 40u);  // intrinsics, both poses, T_cam_imu, M, biases, gravity, clock
  int within = 0;
  for (const HalvesRow& r : out.halves) {
    std::printf("%-24s diff %+.3e  combined sigma %.3e  %+.2f\n", r.name.c_str(), r.diff, r.sigma, r.ratio);
    within += std::abs(r.ratio) <= 3.0;
    EXPECT_LE(std::abs(r.ratio), 3.0) << r.name;
  }
  std::printf("%d of %zu within 3 combined sigma\n", within, out.halves.size());
}

// A hand-eye station set: n stations of a robot carrying a camera over a 9x7 board (3 cm), exact robot
// poses, corners with Gaussian noise (sigma_px). Station k's image and robot pose share the stamp k.
Dataset StationSet(int n, double sigma_px, unsigned seed) {
  const double K[kNumIntrinsics] = {620.0, 622.0, 330.0, 245.0, -0.05, 0.12, 2e-4, -3e-4, 0.0};
  const Pose T_tool_cam = Pose::FromRotVec(Eigen::Vector3d(0.02, -0.03, 1.6), Eigen::Vector3d(0.06, -0.03, 0.07));
  const Pose T_base_target = Pose::FromRotVec(Eigen::Vector3d(0.01, 0.02, 0.3), Eigen::Vector3d(0.55, 0.1, 0.0));
  Dataset d;
  d.name = "crossval_stations";
  d.problem_file = "crossval_stations/problem.yaml";
  d.target = TargetSpec{"checkerboard", 7, 9, 0.03, "", {}};
  MakeCheckerboardPoints(&d.target);
  d.camera = CameraSpec{"pinhole-radtan", 640, 480, "cam0_corners.csv"};
  d.noise.corner_px = sigma_px;
  d.robot_discrete = true;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma_px);
  const Eigen::Vector3d board_centre = T_base_target * Eigen::Vector3d(0.12, 0.09, 0.0);
  for (int k = 0; k < n; ++k) {
    // The camera 0.35-0.5 m above the board centre, looking down at it, tilted up to ~0.45 rad.
    const Eigen::Quaterniond look =
        ExpQ(Eigen::Vector3d(0.45 * u(rng), 0.45 * u(rng), 0.6 * u(rng))) * ExpQ(Eigen::Vector3d(M_PI, 0.0, 0.0));
    const double range = 0.42 + 0.08 * u(rng);
    const Pose T_base_cam(look, board_centre - range * (look * Eigen::Vector3d::UnitZ()));
    const Pose T_cam_target = T_base_cam.Inverse() * T_base_target;
    ImageObs im;
    im.stamp_ns = k;
    for (size_t j = 0; j < d.target.points.size(); ++j) {
      double uv[2];
      const Eigen::Vector3d X = T_cam_target * d.target.points[j];
      if (X.z() <= 0.0 || !Project(LensModel::kPinholeRadTan, K, X, uv)) continue;
      const Eigen::Vector2d m(uv[0] + noise(rng), uv[1] + noise(rng));
      if (m.x() < 0.0 || m.y() < 0.0 || m.x() > 639.0 || m.y() > 479.0) continue;
      im.ids.push_back(static_cast<int>(j));
      im.uv.push_back(m);
    }
    d.images.push_back(im);
    d.robot.push_back(RobotPose{k, T_base_cam * T_tool_cam.Inverse()});
  }
  return d;
}

// The simulated stations are exact (no robot noise), so the hand-eye problem here takes them as exact: the shipped
// configs/hand_eye.yaml estimates a robot noise, whose variance component has nothing to converge to on noise-free
// stations. The configuration is written here with `robot_poses: exact` and the intrinsics estimated.
std::string ExactStationsConfig() {
  const fs::path dir = fs::path(testing::TempDir()) / "rigcal_crossval_exact_cfg";
  fs::create_directories(dir);
  const std::string f = (dir / "hand_eye_exact.yaml").string();
  std::ofstream(f) << "format: rigcal-hand-eye-1\nintrinsics: estimate\nfixed_intrinsics: [k3]\nrobot_poses: exact\n"
                      "loss: {type: none, scale: 3.0}\nnoise:\n  estimate_from_residuals: true\n";
  return f;
}

TEST(Crossval, LeaveOneStationOutOnSimulatedHandEyeGivesJackknifeNearTheReportedSigma) {
  const Dataset d = StationSet(24, 0.3, 17);
  CrossvalOptions o;
  o.split = SplitKind::kJackknife;
  o.quiet = true;
  const CrossvalOutput out = RunCrossval(d, ExactStationsConfig(), o);
  ASSERT_EQ(out.runs.size(), 24u);
  for (const std::string& e : out.run_errors) EXPECT_EQ(e, "");
  std::vector<double> hand_eye;
  for (const JackknifeRow& r : out.jackknife) {
    std::printf("%-20s sigma %.3e  jackknife %.3e  ratio %.3f (%d runs)\n", r.name.c_str(), r.sigma, r.jackknife_sigma,
                r.ratio, r.runs);
    EXPECT_EQ(r.runs, 24);
    if (r.name.rfind("T_", 0) == 0) hand_eye.push_back(r.ratio);
  }
  // A jackknife variance from n = 24 has a relative standard error of at least sqrt(2 / (n - 1)) = 0.29, its
  // square root half that (0.15, more for the jackknife's own excess variability): each ratio within issue 13's
  // factor 2, and the median of the twelve hand-eye and robot-world entries within [0.8, 1.25] (the median of
  // twelve such ratios scatters by about 0.15 / sqrt(12) * 1.25 = 0.05 if they were independent; they are not).
  ASSERT_EQ(hand_eye.size(), 12u);
  for (double x : hand_eye) {
    EXPECT_GT(x, 0.5);
    EXPECT_LT(x, 2.0);
  }
  std::sort(hand_eye.begin(), hand_eye.end());
  const double median = 0.5 * (hand_eye[5] + hand_eye[6]);
  std::printf("median ratio of the hand-eye entries %.3f\n", median);
  EXPECT_GT(median, 0.8);
  EXPECT_LT(median, 1.25);
}

TEST(CrossvalCommand, WritesTheTableFilesAndRejectsBadInputWritingNothing) {
  const fs::path dir = fs::path(testing::TempDir()) / "rigcal_crossval_cmd";
  fs::remove_all(dir);
  fs::create_directories(dir / "data");
  WriteDataset(StationSet(8, 0.3, 5), (dir / "data").string());
  const std::string problem = (dir / "data" / "problem.yaml").string();
  const std::string config = kSource + "/configs/hand_eye.yaml";
  const fs::path out = dir / "out";
  EXPECT_EQ(Rigcal("crossval " + problem + " --config " + config + " --split sideways --out " + out.string()), 2);
  EXPECT_EQ(Rigcal("crossval " + problem + " --config " + config + " --margin -1 --out " + out.string()), 2);
  EXPECT_EQ(Rigcal("crossval " + problem + " --config " + config + " --cut 100 --out " + out.string()), 2);
  EXPECT_FALSE(fs::exists(out));
  ASSERT_EQ(Rigcal("crossval " + problem + " --config " + config + " --split jackknife --quiet --out " + out.string()),
            0);
  for (const char* f : {"crossval.csv", "crossval.yaml", "jackknife_runs.csv", "full/result.yaml"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const YAML::Node y = YAML::LoadFile((out / "crossval.yaml").string());
  EXPECT_EQ(y["format"].as<std::string>(), "rigcal-crossval-1");
  EXPECT_EQ(y["stations"]["count"].as<int>(), 8);
  EXPECT_EQ(y["summary"]["compared"].as<int>(), static_cast<int>(y["table"].size()));
  // Halves of the same station set: 4 stations each (stations are split by count, without a margin).
  const fs::path halves = dir / "halves";
  ASSERT_EQ(Rigcal("crossval " + problem + " --config " + config + " --split halves --quiet --out " + halves.string()),
            0);
  const YAML::Node h = YAML::LoadFile((halves / "crossval.yaml").string());
  EXPECT_EQ(h["first_half"]["images"].as<int>(), 4);
  EXPECT_EQ(h["second_half"]["robot_poses"].as<int>(), 4);
  EXPECT_TRUE(fs::exists(halves / "half1" / "result.yaml"));
  EXPECT_FALSE(fs::exists(halves / "full"));  // stations need no clock: no solve of the whole
}

}  // namespace
}  // namespace rigcal
