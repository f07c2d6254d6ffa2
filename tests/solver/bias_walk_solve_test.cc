// The IMU biases as random walks and the variance components in the joint problem, end to end on simulated data
// with ground truth the solver never sees: the simulator's bias path (SimOutput::bias_path) is recovered within
// the sigmas of imu_bias.csv, the variance components find the simulated noise, and a recording without a walk keeps
// constant biases with noise factors of 1. The shipped configs/joint.yaml is used as it is.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <sstream>

#include "engine_compare.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/joint_solver.h"

namespace rigcal {
namespace {

const std::string kTiny = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";
const std::string kJoint = std::string(RIGCAL_SOURCE_DIR) + "/configs/joint.yaml";

SimConfig Tiny(uint64_t seed, double gyro_rw, double accel_rw) {
  SimConfig c = LoadSimConfig(kTiny);
  c.seed = seed;
  c.quiet = true;
  c.gyro_bias_random_walk = gyro_rw;
  c.accel_bias_random_walk = accel_rw;
  return c;
}

JointConfig Shipped() {
  JointConfig c = LoadJointConfig(kJoint);
  c.quiet = true;
  return c;
}

// imu_bias.csv: stamp_ns, t_s, bg (3), sigma_bg (3), ba (3), sigma_ba (3).
struct Knot {
  int64_t stamp;
  double v[12];
};
std::vector<Knot> ReadKnots(const std::string& csv) {
  std::vector<Knot> out;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string f;
    Knot k{};
    std::getline(ls, f, ',');
    k.stamp = std::stoll(f);
    std::getline(ls, f, ',');
    for (double& x : k.v) {
      std::getline(ls, f, ',');
      x = std::stod(f);
    }
    out.push_back(k);
  }
  return out;
}

// The true bias at a stamp: linear between the two samples around it.
Eigen::Matrix<double, 6, 1> TrueBias(const std::vector<ImuBiasSample>& path, int64_t stamp) {
  size_t i = 0;
  while (i + 2 < path.size() && path[i + 1].stamp_ns < stamp) ++i;
  const double l = std::clamp(static_cast<double>(stamp - path[i].stamp_ns) /
                                  static_cast<double>(path[i + 1].stamp_ns - path[i].stamp_ns),
                              0.0, 1.0);
  Eigen::Matrix<double, 6, 1> b;
  b << (1 - l) * path[i].gyro_bias + l * path[i + 1].gyro_bias, (1 - l) * path[i].accel_bias + l * path[i + 1].accel_bias;
  return b;
}

// The data's estimate of a group's noise against its configured figure: the factor applied before the last solve
// times the last round's.
double Factor(const YAML::Node& g) { return g["factor"].as<double>() * g["last_round_factor"].as<double>(); }

TEST(BiasWalkSolve, RecoversASimulatedRandomWalkWithinItsSigmaBand) {
  // Walks of 2e-4 rad/s^2/sqrt(Hz) and 3e-3 m/s^3/sqrt(Hz): characteristic times 0.85 s and 0.67 s against the
  // 49 s recording, so the shipped rule (model auto) must choose the walk for both.
  const SimOutput sim = Simulate(Tiny(5, 2e-4, 3e-3));
  ASSERT_FALSE(sim.bias_path.empty());
  const JointOutput out = SolveJoint(sim.dataset, Shipped());
  const Result& r = out.result;
  ASSERT_TRUE(r.extra["imu_bias"]);
  EXPECT_EQ(r.extra["imu_bias"]["gyro"]["model"].as<std::string>(), "random_walk");
  EXPECT_EQ(r.extra["imu_bias"]["accel"]["model"].as<std::string>(), "random_walk");
  ASSERT_TRUE(r.files.count(kImuBiasFile));
  const std::vector<Knot> knots = ReadKnots(r.files.at(kImuBiasFile));
  ASSERT_GE(knots.size(), 20u);
  int within = 0, total = 0;
  double z2 = 0, err2_walk[2] = {0, 0}, err2_const[2] = {0, 0};
  Eigen::Matrix<double, 6, 1> mean_truth = Eigen::Matrix<double, 6, 1>::Zero();
  for (const Knot& k : knots) mean_truth += TrueBias(sim.bias_path, k.stamp) / knots.size();
  for (const Knot& k : knots) {
    const Eigen::Matrix<double, 6, 1> t = TrueBias(sim.bias_path, k.stamp);
    for (int a = 0; a < 6; ++a) {
      const double est = k.v[a < 3 ? a : a + 3], sigma = k.v[a < 3 ? a + 3 : a + 6];
      ASSERT_GT(sigma, 0) << "knot " << k.stamp << " axis " << a;
      const double z = (est - t[a]) / sigma;
      z2 += z * z;
      within += std::abs(z) < 3;
      ++total;
      err2_walk[a / 3] += (est - t[a]) * (est - t[a]);
      err2_const[a / 3] += (mean_truth[a] - t[a]) * (mean_truth[a] - t[a]);
    }
  }
  // Within the 3-sigma band (99.7 % for a Gaussian; the knots are correlated, so at least 95 %), and the mean
  // squared normalised error near 1 (neither sigmas far too small nor far too large).
  EXPECT_GE(within, 0.95 * total) << within << " of " << total;
  EXPECT_GT(z2 / total, 0.25);
  EXPECT_LT(z2 / total, 2.5);
  // The gyro walk is followed: its path error is well below the best constant bias's (the accelerometer's walk
  // hides behind gravity and the trajectory on this short recording: its band holds, but it is wide).
  EXPECT_LT(std::sqrt(err2_walk[0]), 0.5 * std::sqrt(err2_const[0])) << "gyro";
  std::printf("path RMS error: gyro %.3g (constant %.3g) rad/s, accel %.3g (constant %.3g) m/s^2; %d of %d within 3 sigma, mean z^2 %.3f\n", std::sqrt(err2_walk[0] / (total / 2)), std::sqrt(err2_const[0] / (total / 2)), std::sqrt(err2_walk[1] / (total / 2)), std::sqrt(err2_const[1] / (total / 2)), within, total, z2 / total);
  // The variance components find the simulated noise: every factor near 1 (the dataset's figures are the truth).
  const YAML::Node groups = r.extra["variance_components"]["groups"];
  for (const char* g : {"corners", "gyro", "accel", "robot_rotation", "robot_position"})
    EXPECT_NEAR(Factor(groups[g]), 1.0, 0.05) << g;
  // The walks' densities are the dataset's (the prior), not components (variance_components.walk_densities).
  EXPECT_FALSE(groups["gyro_bias_walk"]);
  EXPECT_DOUBLE_EQ(r.extra["imu_bias"]["gyro"]["random_walk_density"].as<double>(), 2e-4);
  EXPECT_DOUBLE_EQ(r.extra["imu_bias"]["accel"]["random_walk_density"].as<double>(), 3e-3);
  // The calibration itself still within its sigmas.
  std::map<std::string, double> truth;
  for (const auto& t : sim.truth) truth[t.name] = t.value;
  int checked = 0;
  for (const auto& e : r.estimates) {
    if (!e.sigma || !truth.count(e.name) || e.name.find(".r") != std::string::npos) continue;
    EXPECT_LT(std::abs(truth.at(e.name) - e.value), 4.5 * *e.sigma) << e.name;
    ++checked;
  }
  EXPECT_GT(checked, 30);
}

// Bias knots make many calibration columns (about 300 here, each local in time): the banded engine factors the whole
// matrix by CHOLMOD (problem/lm.h; WholeFactorIsCheaper, whose own test is in tests/problem/information_test.cc). It takes Ceres's steps: every estimate and every bias knot within 1e-6 of its
// sigma, every sigma within 1e-6, in the same number of iterations.
TEST(BiasWalkSolve, TheBandedEngineWithManyCalibrationColumnsTakesCeresSteps) {
  const SimOutput sim = Simulate(Tiny(6, 2e-4, 3e-3));
  JointConfig c = Shipped();
  ASSERT_EQ(c.engine, "banded");
  const JointOutput a = SolveJoint(sim.dataset, c);
  c.engine = "ceres";
  const JointOutput b = SolveJoint(sim.dataset, c);
  ASSERT_GT(a.result.solver["calibration_parameters"].as<int>(), 200);  // the bias knots' columns
  const int compared = ExpectSameEstimates(a.result, b.result, 1e-6);
  EXPECT_GT(compared, 30);
  const std::vector<Knot> ka = ReadKnots(a.result.files.at(kImuBiasFile)), kb = ReadKnots(b.result.files.at(kImuBiasFile));
  ASSERT_EQ(ka.size(), kb.size());
  ASSERT_GE(ka.size(), 20u);
  for (size_t i = 0; i < ka.size(); ++i)
    for (int a6 = 0; a6 < 6; ++a6) {
      const int v = a6 < 3 ? a6 : a6 + 3, sd = a6 < 3 ? a6 + 3 : a6 + 6;
      EXPECT_LT(std::abs(ka[i].v[v] - kb[i].v[v]), 1e-6 * kb[i].v[sd]) << "knot " << i << " axis " << a6;
      EXPECT_NEAR(ka[i].v[sd] / kb[i].v[sd], 1.0, 1e-6) << "knot " << i << " axis " << a6;
    }
  EXPECT_EQ(a.result.solver["iterations"].as<int>(), b.result.solver["iterations"].as<int>());
}

TEST(BiasWalkSolve, WithoutAWalkTheBiasesStayConstantAndTheNoiseFactorsNearOne) {
  const SimOutput sim = Simulate(Tiny(6, 0.0, 0.0));
  const JointOutput out = SolveJoint(sim.dataset, Shipped());
  const Result& r = out.result;
  EXPECT_EQ(r.extra["imu_bias"]["gyro"]["model"].as<std::string>(), "constant");
  EXPECT_EQ(r.extra["imu_bias"]["accel"]["model"].as<std::string>(), "constant");
  EXPECT_FALSE(r.files.count(kImuBiasFile));
  EXPECT_EQ(r.Find("imu.gyro.bias_end.x"), nullptr);
  const YAML::Node vc = r.extra["variance_components"];
  EXPECT_TRUE(vc["converged"].as<bool>());
  EXPECT_EQ(vc["rounds"].size(), 1u);  // nothing to iterate on a simulation with the right noise figures
  for (const char* g : {"corners", "gyro", "accel", "robot_rotation", "robot_position"})
    EXPECT_NEAR(Factor(vc["groups"][g]), 1.0, 0.03) << g;
}

}  // namespace
}  // namespace rigcal
