// The camera-IMU rig without a robot (configs/camera_imu.yaml, rig: camera_imu): end to end on simulated data
// with ground truth the solver never sees, and the configuration's contract.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "engine_compare.h"
#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/init.h"
#include "rigcal/solver/joint_solver.h"
#include "../static/static_test_util.h"

namespace rigcal {
namespace {

const std::string kTiny = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";
const std::string kCameraImu = std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_imu.yaml";

using rigcal_test::PoseOf;
using rigcal_test::Sigma;
using rigcal_test::Value;

struct Sim {
  SimOutput out;
  SimTruth truth;
};

// The tiny seed experiment with a camera latency, the robot stream removed: a camera and an IMU moved in
// front of a board. identity_m: the IMU's M at identity (what configs/camera_imu.yaml assumes by default).
Sim CameraImuSim(uint64_t seed, double latency, bool identity_m) {
  SimConfig c = LoadSimConfig(kTiny);
  c.seed = seed;
  c.quiet = true;
  // Shorter than the tiny experiment (about 30 s): half-second single-axis sines, an 8 s experiment.
  c.trajectory.axis_duration = 2.0;
  c.trajectory.axis_frequency = 0.5;
  c.trajectory.experiment_duration = 8.0;
  c.truth_overrides.push_back({"clock.camera_latency", latency});
  if (identity_m) {
    static const char* kA[] = {"M00", "M10", "M11", "M20", "M21", "M22"};
    for (int i = 0; i < 6; ++i) c.truth_overrides.push_back({std::string("imu.accel.") + kA[i], (i == 0 || i == 2 || i == 5) ? 1.0 : 0.0});
    for (int i = 0; i < 9; ++i)
      c.truth_overrides.push_back({"imu.gyro.M" + std::to_string(i / 3) + std::to_string(i % 3), i % 4 == 0 ? 1.0 : 0.0});
  }
  Sim s{Simulate(c), c.EffectiveTruth()};
  s.out.dataset.robot.clear();
  return s;
}

// The camera poses standing in for the robot's (CameraPoseDataset): found on several threads, the same poses, in
// the images' order, as on one; an image beyond the IMU's span left out on both.
TEST(CameraImu, TheImagesPosesAreTheSameOnEveryNumberOfThreads) {
  Sim sim = CameraImuSim(15, 0.0, true);
  Dataset& d = sim.out.dataset;
  ImageObs late = d.images.back();
  late.stamp_ns = d.imu.back().stamp_ns + 1000000000;
  d.images.push_back(late);
  JointConfig c = LoadJointConfig(kCameraImu);
  c.quiet = true;
  CalibState s;
  InitReport report;
  InitIntrinsics(d, c, &s, &report);
  InitReport r1, r3;
  const Dataset one = CameraPoseDataset(d, s, &r1, 1), three = CameraPoseDataset(d, s, &r3, 3);
  ASSERT_GT(one.robot.size(), 10u);
  EXPECT_LT(one.robot.size(), d.images.size());  // the late image
  ASSERT_EQ(one.robot.size(), three.robot.size());
  EXPECT_EQ(r1.hand_eye_frames, r3.hand_eye_frames);
  for (size_t i = 0; i < one.robot.size(); ++i) {
    EXPECT_EQ(one.robot[i].stamp_ns, three.robot[i].stamp_ns) << i;
    EXPECT_EQ(one.robot[i].T_base_tool.p, three.robot[i].T_base_tool.p) << i;
    EXPECT_EQ(one.robot[i].T_base_tool.q.coeffs(), three.robot[i].T_base_tool.q.coeffs()) << i;
  }
}

// A second camera's start (InitExtraCameras: both cameras' poses at each shared stamp, on the threads): the same pose
// in camera 0 on 1 and 3 threads and on a second run, to the bit; a camera that sees camera 0's corners (with pixel
// noise of its own) with its intrinsics sits at camera 0.
TEST(CameraImu, TheSecondCamerasStartIsTheSameOnEveryNumberOfThreads) {
  Sim sim = CameraImuSim(16, 0.0, true);
  Dataset& d = sim.out.dataset;
  JointConfig c = LoadJointConfig(kCameraImu);
  c.quiet = true;
  CalibState s1, s3;
  InitReport report;
  InitIntrinsics(d, c, &s1, &report);
  s3 = s1;
  // Camera 1 sees camera 0's corners, with camera 0's intrinsics as its nominal ones.
  CameraData second;
  second.spec = d.camera;
  second.spec.nominal_intrinsics = NominalIntrinsics{};
  for (int i = 0; i < kNumIntrinsics; ++i) second.spec.nominal_intrinsics->values[i] = s1.intrinsics[i];
  second.images = d.images;
  std::mt19937 rng(4);
  std::normal_distribution<double> px(0.0, 0.3);
  for (ImageObs& im : second.images)  // its own pixel noise: each image's relative pose its own
    for (Eigen::Vector2d& uv : im.uv) uv += Eigen::Vector2d(px(rng), px(rng));
  d.more_cameras.push_back(second);
  c.threads = 1;
  InitExtraCameras(d, c, &s1, true);
  c.threads = 3;
  InitExtraCameras(d, c, &s3, true);
  CalibState again = s3;
  InitExtraCameras(d, c, &again, true);
  ASSERT_EQ(s1.cams.size(), 1u);
  ASSERT_EQ(again.cams.size(), 1u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(again.cams[0].p_cam0_cam[i], s3.cams[0].p_cam0_cam[i]) << i;
  ASSERT_EQ(s3.cams.size(), 1u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(s1.cams[0].q_cam0_cam[i], s3.cams[0].q_cam0_cam[i]) << i;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(s1.cams[0].p_cam0_cam[i], s3.cams[0].p_cam0_cam[i]) << i;
    EXPECT_LT(std::abs(s1.cams[0].p_cam0_cam[i]), 2e-3) << i;  // m
    EXPECT_GT(std::abs(s1.cams[0].p_cam0_cam[i]), 0.0) << i;   // the noise reached it
  }
  EXPECT_GT(std::abs(s1.cams[0].q_cam0_cam[3]), 1 - 1e-6);
}

TEST(CameraImu, RecoversImuExtrinsicsLatencyBiasesAndGravityWithoutARobot) {
  const double latency = 0.004;  // s
  const Sim sim = CameraImuSim(11, latency, true);
  JointConfig c = LoadJointConfig(kCameraImu);
  c.quiet = true;
  c.knot_spacing = 0.04;  // the simulated motion is a robot's: smooth
  const JointOutput out = SolveJoint(sim.out.dataset, c);
  const Result& r = out.result;
  const SimTruth& t = sim.truth;
  // No robot blocks and no robot clock in the result.
  EXPECT_EQ(r.Find("T_tool_cam.tx"), nullptr);
  EXPECT_EQ(r.Find("T_base_target.tx"), nullptr);
  EXPECT_EQ(r.Find("clock.offset"), nullptr);

  // T_cam_imu.
  const Pose T_ci_true(ExpQ(Eigen::Vector3d(t.T_cam_imu[3], t.T_cam_imu[4], t.T_cam_imu[5])),
                       Eigen::Vector3d(t.T_cam_imu[0], t.T_cam_imu[1], t.T_cam_imu[2]));
  const Pose T_ci = PoseOf(r, "T_cam_imu");
  const Eigen::Vector3d dp = T_ci_true.p - T_ci.p;
  const Eigen::Vector3d dr = RotationErrorLeft(T_ci_true.q, T_ci.q);
  const char* ax = "xyz";
  for (int k = 0; k < 3; ++k) {
    const std::string a(1, ax[k]);
    EXPECT_LT(std::abs(dp[k]), 4.5 * Sigma(r, "T_cam_imu.t" + a)) << "t" << a << " err " << dp[k];
    EXPECT_LT(std::abs(dr[k]), 4.5 * Sigma(r, "T_cam_imu.r" + a)) << "r" << a << " err " << dr[k];
    EXPECT_LT(std::abs(dp[k]), 5e-3);
    EXPECT_LT(std::abs(dr[k]), 0.002);
  }
  // The camera-IMU time offset.
  const double e_lat = Value(r, "clock.camera_latency") - latency;
  EXPECT_LT(std::abs(e_lat), 4.5 * Sigma(r, "clock.camera_latency")) << "latency err " << e_lat;
  EXPECT_LT(std::abs(e_lat), 2e-4);
  // Biases.
  for (int k = 0; k < 3; ++k) {
    for (const char* b : {"imu.gyro.bias.", "imu.accel.bias."}) {
      const std::string n = std::string(b) + ax[k];
      const double truth = b[4] == 'g' ? t.gyro_bias[k] : t.accel_bias[k];
      EXPECT_LT(std::abs(Value(r, n) - truth), 4.5 * Sigma(r, n)) << n << " " << Value(r, n) << " truth " << truth;
    }
  }
  // Gravity in the target frame: R_base_target^T g_base.
  const Eigen::Quaterniond q_bt = ExpQ(Eigen::Vector3d(t.T_base_target[3], t.T_base_target[4], t.T_base_target[5]));
  const Eigen::Vector3d g_target = q_bt.conjugate() * Eigen::Vector3d(t.gravity[0], t.gravity[1], t.gravity[2]);
  const Eigen::Vector3d g(Value(r, "gravity.x"), Value(r, "gravity.y"), Value(r, "gravity.z"));
  EXPECT_LT(std::acos(std::min(1.0, g.normalized().dot(g_target.normalized()))), 2e-3)
      << "gravity " << g.transpose() << " truth " << g_target.transpose();
  std::printf("camera_imu sim: lever arm err (%.3f %.3f %.3f) mm, rotation err (%.4f %.4f %.4f) deg, latency err "
              "%.4f ms (sigma %.4f ms)\n",
              dp.x() * 1e3, dp.y() * 1e3, dp.z() * 1e3, dr.x() * 180 / M_PI, dr.y() * 180 / M_PI, dr.z() * 180 / M_PI,
              e_lat * 1e3, Sigma(r, "clock.camera_latency") * 1e3);
}

// The solve's speed-ups (README, Speed) move no estimate: a start solved without the robust losses first
// (solver.loss_free_start_ratio, here forced by 1), the warm trust region of the solves after the first and the
// intermediate tolerance against Ceres's plain Levenberg-Marquardt at function_tolerance in every solve (ratio 0,
// warm_trust_region 1e4 = Ceres's initial radius, intermediate = final tolerance), on the same data. Every estimate
// within 0.02 sigma and every sigma within 1 %; the truth within 4.5 sigma; no more iterations than the plain solves.
TEST(CameraImu, TheSolvesSpeedUpsMoveNoEstimate) {
  const Sim sim = CameraImuSim(13, 0.003, true);
  JointConfig fast = LoadJointConfig(kCameraImu);
  fast.quiet = true;
  fast.knot_spacing = 0.04;
  fast.loss_free_start_ratio = 1.0;
  JointConfig plain = fast;
  plain.loss_free_start_ratio = 0.0;
  plain.warm_trust_region = 1e4;
  plain.intermediate_function_tolerance = plain.function_tolerance;
  const JointOutput a = SolveJoint(sim.out.dataset, fast);
  const JointOutput b = SolveJoint(sim.out.dataset, plain);
  const YAML::Node rounds = a.result.solver["rounds"];
  ASSERT_GE(rounds.size(), 2u);
  EXPECT_TRUE(rounds[0]["without_losses"] && rounds[0]["without_losses"].as<bool>());
  // The solve the variance components follow stops at the intermediate tolerance; they settle at once on this
  // simulation, and the final solve goes on from there to function_tolerance (until session 22 it never ran).
  EXPECT_EQ(rounds.size(), 3u);
  for (const YAML::Node& n : b.result.solver["rounds"]) EXPECT_FALSE(n["without_losses"]);
  int compared = 0;
  for (const Estimate& e : b.result.estimates) {
    if (!e.sigma) continue;
    const Estimate* f = a.result.Find(e.name);
    ASSERT_TRUE(f && f->sigma) << e.name;
    EXPECT_LT(std::abs(f->value - e.value), 0.02 * *e.sigma) << e.name;
    EXPECT_NEAR(*f->sigma / *e.sigma, 1.0, 0.01) << e.name;
    ++compared;
  }
  EXPECT_GT(compared, 20);
  const double e_lat = Value(a.result, "clock.camera_latency") - 0.003;
  EXPECT_LT(std::abs(e_lat), 4.5 * Sigma(a.result, "clock.camera_latency")) << "latency err " << e_lat;
  const int it_fast = a.result.solver["iterations"].as<int>(), it_plain = b.result.solver["iterations"].as<int>();
  EXPECT_LE(it_fast, it_plain);
  std::printf("camera_imu sim: %d iterations with the speed-ups, %d without\n", it_fast, it_plain);
}

// The engines of solver.engine on a camera-IMU rig with the shipped configuration: rigcal's Levenberg-Marquardt and
// Ceres's give every estimate within 1e-5 of its sigma and every sigma within 1e-5, in the same iterations.
TEST(CameraImu, TheBandedEngineTakesCeresStepsToTheSameSolution) {
  const Sim sim = CameraImuSim(14, 0.002, true);
  JointConfig c = LoadJointConfig(kCameraImu);
  c.quiet = true;
  c.knot_spacing = 0.04;
  ASSERT_EQ(c.engine, "banded");
  const JointOutput a = SolveJoint(sim.out.dataset, c);
  c.engine = "ceres";
  const JointOutput b = SolveJoint(sim.out.dataset, c);
  const int compared = ExpectSameEstimates(a.result, b.result, 1e-5);
  EXPECT_GT(compared, 20);
  EXPECT_EQ(a.result.solver["iterations"].as<int>(), b.result.solver["iterations"].as<int>());
}

TEST(CameraImu, TheDatasetsNominalIntrinsicsAreHeldByDefault) {
  // configs/camera_imu.yaml (dataset_intrinsics: fixed) on a dataset that carries nominal intrinsics (as the
  // EuRoC import writes them): the result holds exactly those, status fixed, and says where they came from.
  Sim sim = CameraImuSim(12, 0.0, true);
  NominalIntrinsics ni;
  ni.model = sim.out.dataset.camera.model;
  for (int i = 0; i < kNumIntrinsics; ++i) ni.values[i] = sim.truth.intrinsics[i] * (1.0 + 1e-4 * (i < 4));
  ni.source = "test: the truth, off by 1e-4 in fx fy cx cy";
  sim.out.dataset.camera.nominal_intrinsics = ni;
  JointConfig c = LoadJointConfig(kCameraImu);
  EXPECT_EQ(c.dataset_intrinsics, "fixed");
  c.quiet = true;
  c.knot_spacing = 0.04;
  const JointOutput out = SolveJoint(sim.out.dataset, c);
  const Result& r = out.result;
  for (const char* n : {"camera.fx", "camera.fy", "camera.cx", "camera.cy", "camera.k1"}) {
    const Estimate* e = r.Find(n);
    ASSERT_TRUE(e) << n;
    EXPECT_EQ(e->status, "fixed") << n;
    EXPECT_FALSE(e->sigma) << n;
  }
  EXPECT_EQ(Value(r, "camera.fx"), ni.values[0]);
  EXPECT_EQ(Value(r, "camera.cy"), ni.values[3]);
  EXPECT_NE(r.extra["initialisation"]["intrinsics"].as<std::string>().find("held at the dataset's nominal"),
            std::string::npos);
}

TEST(CameraImu, SimulatedMisalignmentIsRecoveredWhenMIsEstimated) {
  const Sim sim = CameraImuSim(12, 0.0, false);
  JointConfig c = LoadJointConfig(kCameraImu);
  c.quiet = true;
  c.knot_spacing = 0.04;
  c.blocks.accel_M.mode = BlockMode::kEstimate;
  c.blocks.gyro_M.mode = BlockMode::kEstimate;
  const JointOutput out = SolveJoint(sim.out.dataset, c);
  const Result& r = out.result;
  int checked = 0;
  static const char* kA[] = {"M00", "M10", "M11", "M20", "M21", "M22"};
  for (int i = 0; i < 6; ++i) {
    const std::string n = std::string("imu.accel.") + kA[i];
    if (!(Sigma(r, n) > 0)) continue;
    EXPECT_LT(std::abs(Value(r, n) - sim.truth.accel_M[i]), 4.5 * Sigma(r, n)) << n;
    ++checked;
  }
  for (int i = 0; i < 9; ++i) {
    const std::string n = "imu.gyro.M" + std::to_string(i / 3) + std::to_string(i % 3);
    if (!(Sigma(r, n) > 0)) continue;
    EXPECT_LT(std::abs(Value(r, n) - sim.truth.gyro_M[i]), 4.5 * Sigma(r, n)) << n;
    ++checked;
  }
  EXPECT_GE(checked, 12);
}

TEST(CameraImu, TheRobotRigWithoutRobotPosesPointsToTheCameraImuConfiguration) {
  Sim sim = CameraImuSim(13, 0.0, true);
  JointConfig c = LoadJointConfig("");
  c.quiet = true;
  try {
    SolveJoint(sim.out.dataset, c);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera_imu"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rigcal
