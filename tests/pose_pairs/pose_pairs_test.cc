// The pose-pair problem at stations (solver/pose_pairs.h): simulated eye-in-hand and eye-to-hand rigs (the
// truth unknown to the solver, noise on the camera's target poses), and MoveIt Calibration's 50 real eye-to-hand
// pairs through the commands a user types (`rigcal import moveit`, `rigcal solve --config configs/pose_pairs.yaml`)
// against MoveIt's expected answer and OpenCV's Park solution on the same pairs (the data's README).
#include "rigcal/solver/pose_pairs.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <random>

#include "../static/static_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using rigcal_test::Get;
using rigcal_test::PoseOf;

struct Truth {
  Pose X, Z;
};

// 20 stations: the tool turned up to ~60 deg about random axes, moved within 0.3 m; the camera's target pose
// measured with `rot_sigma` rad (left, camera frame) and `pos_sigma` m per axis.
Dataset Simulate(bool eye_to_hand, const Truth& t, int stations, double rot_sigma, double pos_sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Dataset d;
  d.name = "sim_pose_pairs";
  d.target.type = "";
  d.robot_discrete = true;
  d.rig = eye_to_hand ? "eye_to_hand" : "eye_in_hand";
  for (int i = 0; i < stations; ++i) {
    const Pose A = Pose::FromRotVec(Eigen::Vector3d(0.6 * u(rng), 0.6 * u(rng), 1.0 * u(rng)),
                                    Eigen::Vector3d(0.4 + 0.15 * u(rng), 0.15 * u(rng), 0.4 + 0.15 * u(rng)));
    const Pose C = eye_to_hand ? A.Inverse() : A;
    const Pose B = (C * t.X).Inverse() * t.Z;
    const Eigen::Vector3d phi(rot_sigma * n(rng), rot_sigma * n(rng), rot_sigma * n(rng));
    const Eigen::Vector3d dp(pos_sigma * n(rng), pos_sigma * n(rng), pos_sigma * n(rng));
    const int64_t stamp = static_cast<int64_t>(i) * 1000000000LL;
    d.robot.push_back(RobotPose{stamp, A});
    d.target_poses.push_back(TargetPoseObs{stamp, Pose(ExpQ<double>(phi) * B.q, B.p + dp)});
  }
  return d;
}

// The error vector (truth - estimate; rotations as phi with R_true = Exp(phi) R_est) in the order of the result's
// covariance, and its NEES.
double Nees(const Result& r, const std::string& xn, const std::string& zn, const Truth& t) {
  std::map<std::string, double> err;
  for (const auto& [name, truth] : {std::pair<std::string, Pose>{xn, t.X}, {zn, t.Z}}) {
    const Pose est = PoseOf(r, name);
    const Eigen::Vector3d phi = RotationErrorLeft(truth.q, est.q);
    const Eigen::Vector3d dp = truth.p - est.p;
    const char* ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      err[name + ".r" + ax[k]] = phi[k];
      err[name + ".t" + ax[k]] = dp[k];
    }
  }
  Eigen::VectorXd e(r.covariance_names.size());
  for (size_t i = 0; i < r.covariance_names.size(); ++i) e[i] = err.at(r.covariance_names[i]);
  return e.dot(r.covariance.ldlt().solve(e));
}

void CheckWithinSigmas(const Result& r, const std::string& xn, const std::string& zn, const Truth& t) {
  for (const auto& [name, truth] : {std::pair<std::string, Pose>{xn, t.X}, {zn, t.Z}}) {
    const Pose est = PoseOf(r, name);
    const Eigen::Vector3d phi = RotationErrorLeft(truth.q, est.q);
    const char* ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      const Estimate& er = Get(r, name + ".r" + ax[k]);
      const Estimate& et = Get(r, name + ".t" + ax[k]);
      ASSERT_TRUE(er.sigma && et.sigma) << name;
      EXPECT_LT(std::abs(phi[k]), 4.5 * *er.sigma) << name << ".r" << ax[k];
      EXPECT_LT(std::abs(truth.p[k] - est.p[k]), 4.5 * *et.sigma) << name << ".t" << ax[k];
    }
  }
}

Truth SomeTruth() {
  return {Pose::FromRotVec(Eigen::Vector3d(-2.08, -1.52, 0.49), Eigen::Vector3d(0.66, -0.25, 0.83)),
          Pose::FromRotVec(Eigen::Vector3d(0.01, -0.02, 0.3), Eigen::Vector3d(0.001, 0.0002, 0.0057))};
}

constexpr double kChi2_12_999 = 32.909;  // 99.9 % quantile of chi-square with 12 dof

TEST(PosePairs, SimulatedEyeToHandRecoversTheTruthWithinItsSigmas) {
  const Truth t = SomeTruth();
  PosePairsConfig c;
  c.quiet = true;
  const Result r = SolvePosePairs(Simulate(true, t, 20, 1e-3, 1e-3, 1), c);
  ASSERT_EQ(r.covariance_names.size(), 12u);
  CheckWithinSigmas(r, "T_base_cam", "T_tool_target", t);
  const double nees = Nees(r, "T_base_cam", "T_tool_target", t);
  std::printf("eye_to_hand, 20 stations: NEES %.2f (12 dof, 99.9 %% bound %.1f)\n", nees, kChi2_12_999);
  EXPECT_LT(nees, kChi2_12_999);
  EXPECT_EQ(r.extra["rig"].as<std::string>(), "eye_to_hand");
}

TEST(PosePairs, SimulatedEyeInHandRecoversTheTruthWithinItsSigmas) {
  Truth t = SomeTruth();
  t.X = Pose::FromRotVec(Eigen::Vector3d(0.02, -0.01, 1.57), Eigen::Vector3d(0.03, -0.05, 0.08));
  t.Z = Pose::FromRotVec(Eigen::Vector3d(3.1, 0.05, 0.0), Eigen::Vector3d(0.5, 0.1, -0.02));
  PosePairsConfig c;
  c.quiet = true;
  const Result r = SolvePosePairs(Simulate(false, t, 20, 2e-3, 0.5e-3, 2), c);
  CheckWithinSigmas(r, "T_tool_cam", "T_base_target", t);
  EXPECT_LT(Nees(r, "T_tool_cam", "T_base_target", t), kChi2_12_999);
}

// Over 40 noise seeds the mean NEES is near its expectation: 12 for known noise; with the noise estimated from
// 20 stations (18 degrees of freedom per axis) about 12 x 18 / 16 = 13.5. The 95 % band of the mean of 40 is
// about +-1.3 around it; the bound [10.5, 16.5] would catch sigmas 20 % off either way.
TEST(PosePairs, SigmasAreHonestOverManyNoiseSeeds) {
  const Truth t = SomeTruth();
  PosePairsConfig c;
  c.quiet = true;
  double sum = 0;
  const int runs = 40;
  for (int s = 0; s < runs; ++s)
    sum += Nees(SolvePosePairs(Simulate(true, t, 20, 1e-3, 1e-3, 100 + s), c), "T_base_cam", "T_tool_target", t);
  const double mean = sum / runs;
  std::printf("mean NEES over %d seeds: %.2f (expected about 13.5)\n", runs, mean);
  EXPECT_GT(mean, 10.5);
  EXPECT_LT(mean, 16.5);
}

TEST(PosePairs, TooFewMatchedStationsIsBadInput) {
  Dataset d = Simulate(true, SomeTruth(), 20, 1e-3, 1e-3, 3);
  for (auto& tp : d.target_poses) tp.stamp_ns += 500000000;  // no stamp matches a robot pose
  PosePairsConfig c;
  c.quiet = true;
  EXPECT_THROW(SolvePosePairs(d, c), InputError);
}

// MoveIt Calibration's 50 real eye-to-hand pairs, as a user runs them. Its test asserts, for the camera in the
// base, Eigen isApprox(ref, 0.01) on the translation (0.659, -0.249, 0.830) m and on the Euler vector
// eulerAngles(0, 1, 2) = (0.230, -2.540, 1.950) rad; OpenCV 4.6's Park gives t = (0.6595, -0.2501, 0.8303) m,
// rvec = (-2.0793, -1.5193, 0.4877) rad (../shared/data/moveit_eye_to_hand/README.md).
TEST(PosePairs, MoveitEyeToHandPairsMatchMoveitAndOpenCvPark) {
  const std::string src = rigcal_test::SharedData("moveit_eye_to_hand");
  if (!fs::exists(src + "/pose_samples.json")) GTEST_SKIP() << src << " is absent";
  const std::string data = rigcal_test::FreshDir("moveit_data"), out = rigcal_test::FreshDir("moveit_out");
  ASSERT_EQ(rigcal_test::RunRigcal("import moveit " + src + " --rig eye_to_hand --out " + data + " --quiet"), 0);
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                                   "/configs/pose_pairs.yaml --out " + out + " --quiet"),
            0);
  const Result r = ReadResult(out + "/result.yaml");
  const Pose cam = PoseOf(r, "T_base_cam");
  // MoveIt's check.
  const Eigen::Vector3d t_ref(0.659, -0.249, 0.830), e_ref(0.230, -2.540, 1.950);
  const Eigen::Vector3d euler = cam.R().eulerAngles(0, 1, 2);
  EXPECT_LE((cam.p - t_ref).norm(), 0.01 * std::min(cam.p.norm(), t_ref.norm()));
  EXPECT_LE((euler - e_ref).norm(), 0.01 * std::min(euler.norm(), e_ref.norm()));
  // OpenCV's Park on the same pairs.
  const Pose park =
      Pose::FromRotVec(Eigen::Vector3d(-2.0793, -1.5193, 0.4877), Eigen::Vector3d(0.6595, -0.2501, 0.8303));
  const double dt = (cam.p - park.p).norm(), dr = RotationErrorLeft(park.q, cam.q).norm();
  EXPECT_LT(dt, 0.002);
  EXPECT_LT(dr, 0.1 * M_PI / 180);
  std::printf(
      "MoveIt pairs: T_base_cam t = (%.4f, %.4f, %.4f) m +- (%.2f, %.2f, %.2f) mm; %.2f mm / %.4f deg from "
      "Park; from MoveIt's answer %.2f mm, Euler vector %.4f rad\n",
      cam.p.x(), cam.p.y(), cam.p.z(), *Get(r, "T_base_cam.tx").sigma * 1e3, *Get(r, "T_base_cam.ty").sigma * 1e3,
      *Get(r, "T_base_cam.tz").sigma * 1e3, dt * 1e3, dr * 180 / M_PI, (cam.p - t_ref).norm() * 1e3,
      (euler - e_ref).norm());
}

}  // namespace
}  // namespace rigcal
