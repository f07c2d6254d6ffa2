// The simulator's IMU bias random walk: the path's increments have the configured variance, the path is what
// the IMU samples carry, its first value is the ground truth, and a zero density reproduces today's datasets.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "rigcal/sim/simulator.h"

namespace rigcal {
namespace {

const std::string kTiny = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";

SimConfig Tiny(double gyro_rw, double accel_rw) {
  SimConfig c = LoadSimConfig(kTiny);
  c.quiet = true;
  c.gyro_bias_random_walk = gyro_rw;
  c.accel_bias_random_walk = accel_rw;
  return c;
}

double TruthValue(const SimOutput& s, const std::string& name) {
  for (const auto& t : s.truth)
    if (t.name == name) return t.value;
  ADD_FAILURE() << "no truth " << name;
  return NAN;
}

TEST(BiasRandomWalk, IncrementsHaveTheConfiguredVariance) {
  const double rw_g = 2e-4, rw_a = 3e-3;  // rad/s^2/sqrt(Hz), m/s^3/sqrt(Hz)
  const SimConfig c = Tiny(rw_g, rw_a);
  const SimOutput s = Simulate(c);
  ASSERT_EQ(s.bias_path.size(), s.dataset.imu.size());
  const double dt = 1.0 / c.imu_rate;
  const size_t n = s.bias_path.size() - 1;
  for (int axis = 0; axis < 6; ++axis) {
    const double expected = (axis < 3 ? rw_g * rw_g : rw_a * rw_a) * dt;  // variance of one step
    double sum = 0.0, ss = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const ImuBiasSample &a = s.bias_path[i], &b = s.bias_path[i + 1];
      const double d =
          axis < 3 ? b.gyro_bias[axis] - a.gyro_bias[axis] : b.accel_bias[axis - 3] - a.accel_bias[axis - 3];
      sum += d;
      ss += d * d;
    }
    // n ~ 9700 increments: the variance ratio has a standard error sqrt(2 / n) = 1.4 %; the mean one of
    // sqrt(expected / n). Both bounds are 4 standard errors.
    const double ratio = ss / n / expected;
    std::printf("axis %d: increment variance / configured %.4f, mean %.3g (sigma of the mean %.3g)\n", axis, ratio,
                sum / n, std::sqrt(expected / n));
    EXPECT_NEAR(ratio, 1.0, 4.0 * std::sqrt(2.0 / n)) << axis;
    EXPECT_LT(std::abs(sum / n), 4.0 * std::sqrt(expected / n)) << axis;
  }
}

TEST(BiasRandomWalk, IsWhatTheImuCarriesAndStartsAtTheTruthAtTheFirstPcStamp) {
  const SimOutput walk = Simulate(Tiny(2e-4, 3e-3));
  const SimOutput still = Simulate(Tiny(0.0, 0.0));
  EXPECT_TRUE(still.bias_path.empty());
  ASSERT_EQ(walk.dataset.imu.size(), still.dataset.imu.size());
  // The first PC stamp is the first IMU sample's; the truth's bias is the path's value there.
  EXPECT_EQ(walk.bias_path.front().stamp_ns, walk.dataset.imu.front().stamp_ns);
  const char* xyz[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(walk.bias_path.front().gyro_bias[k], TruthValue(walk, std::string("imu.gyro.bias.") + xyz[k]));
    EXPECT_EQ(walk.bias_path.front().accel_bias[k], TruthValue(walk, std::string("imu.accel.bias.") + xyz[k]));
  }
  // The walk has its own random stream: the same seed's samples differ by exactly the path's excursion
  // (gyro: b_i - b_0; accelerometer the same), and the other sensors are untouched.
  double largest = 0.0;
  for (size_t i = 0; i < walk.dataset.imu.size(); ++i) {
    const ImuBiasSample& b = walk.bias_path[i];
    ASSERT_EQ(b.stamp_ns, walk.dataset.imu[i].stamp_ns);
    const Eigen::Vector3d dg = walk.dataset.imu[i].gyro - still.dataset.imu[i].gyro;
    const Eigen::Vector3d da = walk.dataset.imu[i].accel - still.dataset.imu[i].accel;
    EXPECT_LT((dg - (b.gyro_bias - walk.bias_path.front().gyro_bias)).norm(), 1e-12) << i;
    EXPECT_LT((da - (b.accel_bias - walk.bias_path.front().accel_bias)).norm(), 1e-11) << i;
    largest = std::max(largest, (b.gyro_bias - walk.bias_path.front().gyro_bias).norm());
  }
  EXPECT_GT(largest, 1e-4);  // the walk did move (over 48 s its std per axis is 2e-4 * sqrt(48) = 1.4e-3 rad/s)
  ASSERT_EQ(walk.dataset.images.size(), still.dataset.images.size());
  EXPECT_EQ(walk.dataset.images[100].uv, still.dataset.images[100].uv);
  EXPECT_EQ(walk.dataset.robot[1000].T_base_tool.p, still.dataset.robot[1000].T_base_tool.p);
}

// Values written by main's binary before the random walk existed (rigcal simulate seed_protocol_tiny.yaml:
// imu0.csv lines 1001 and 6001, robot_poses.csv line 3001, cam0_corners.csv line 20001, printed to 17 digits).
TEST(BiasRandomWalk, ZeroDensityReproducesTodaysDataset) {
  const SimOutput s = Simulate(Tiny(0.0, 0.0));
  auto near = [](double a, double b) { return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b)); };
  const ImuSample& i999 = s.dataset.imu.at(999);
  EXPECT_EQ(i999.stamp_ns, 7195000000LL);
  EXPECT_PRED2(near, i999.gyro.x(), 0.00017649197157715768);
  EXPECT_PRED2(near, i999.gyro.z(), -0.00097920455049793523);
  EXPECT_PRED2(near, i999.accel.y(), -0.61824466148609858);
  const ImuSample& i5999 = s.dataset.imu.at(5999);
  EXPECT_EQ(i5999.stamp_ns, 32195000000LL);
  EXPECT_PRED2(near, i5999.gyro.y(), -0.22403946231420316);
  EXPECT_PRED2(near, i5999.accel.z(), -9.6299975174026411);
  const RobotPose& r = s.dataset.robot.at(2999);
  EXPECT_EQ(r.stamp_ns, 29990000000LL);
  EXPECT_PRED2(near, r.T_base_tool.p.x(), 0.74934914333243607);
  EXPECT_PRED2(near, r.T_base_tool.q.w(), -7.9081511991194812e-05);
  bool found = false;
  for (const ImageObs& im : s.dataset.images) {
    if (im.stamp_ns != 14533333333LL) continue;
    for (size_t k = 0; k < im.ids.size(); ++k) {
      if (im.ids[k] != 19) continue;
      found = true;
      EXPECT_PRED2(near, im.uv[k].x(), 460.98232561010678);
      EXPECT_PRED2(near, im.uv[k].y(), 560.56508198029246);
    }
  }
  EXPECT_TRUE(found);
}

// `rigcal simulate` writes the path beside ground_truth.yaml only when a walk is configured.
TEST(BiasRandomWalk, SimulateWritesThePathBesideTheGroundTruth) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(testing::TempDir()) / "rigcal_bias_walk";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string walk_cfg = (dir / "walk.yaml").string();
  std::ofstream(walk_cfg) << "name: walk\ntrajectory: {axes: {duration: 2}, experiment: {duration: 3}}\n"
                             "imu: {gyro_bias_random_walk: 2.0e-5, accel_bias_random_walk: 3.0e-3}\n";
  const std::string still_cfg = (dir / "still.yaml").string();
  std::ofstream(still_cfg) << "name: still\ntrajectory: {axes: {duration: 2}, experiment: {duration: 3}}\n";
  for (const auto& [cfg, out] : {std::pair<std::string, std::string>{walk_cfg, "walk"}, {still_cfg, "still"}}) {
    const std::string cmd = std::string(RIGCAL_BINARY) + " simulate " + cfg + " --quiet --out " + (dir / out).string() +
                            " > /dev/null 2>&1";
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << cmd;
  }
  EXPECT_FALSE(fs::exists(dir / "still" / kBiasPathFile));
  std::ifstream in(dir / "walk" / kBiasPathFile);
  ASSERT_TRUE(in.good());
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header.rfind("#timestamp [ns],bg_x [rad s^-1]", 0), 0u) << header;
  long lines = 1;
  for (std::string l; std::getline(in, l);) ++lines;
  std::ifstream imu(dir / "walk" / "imu0.csv");
  long imu_lines = -1;
  for (std::string l; std::getline(imu, l);) ++imu_lines;
  EXPECT_EQ(lines, imu_lines);  // one bias per IMU sample
  // Its first row is the truth's bias (configs' default gyro bias x 0.0021 rad/s).
  EXPECT_NEAR(std::stod(first.substr(first.find(',') + 1)), 0.0021, 1e-12);
}

}  // namespace
}  // namespace rigcal
