// The simulator: strapdown integration of its IMU reproduces its poses, measurement models match DESIGN.md,
// determinism, configuration handling, and the command end to end.
#include "rigcal/sim/simulator.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/dataset.h"
#include "rigcal/models/imu_model.h"

namespace fs = std::filesystem;

namespace rigcal {
namespace {

const std::string kShort = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_short.yaml";
const std::string kFull = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol.yaml";

SimConfig FromString(const std::string& yaml) {
  SimConfig c = ParseSimConfig(YamlMap::LoadString(yaml, "test.yaml"));
  c.quiet = true;
  return c;
}

Pose PoseOf(const double* v) {
  return Pose::FromRotVec(Eigen::Vector3d(v[3], v[4], v[5]), Eigen::Vector3d(v[0], v[1], v[2]));
}

// t_robot = t_pc + offset + drift (t_pc - t_pc_first), t_pc_first = -pc_lead - offset (default pc_lead 1.5 s).
double RobotTime(const SimTruth& t, int64_t stamp_ns, double pc_lead = 1.5) {
  const double t_pc = stamp_ns * 1e-9, first = -pc_lead - t.clock_offset;
  return t_pc + t.clock_offset + t.clock_drift * (t_pc - first);
}

// An ideal IMU (no noise, no bias, M = I) at 1 kHz on the short experiment.
const char* kIdealImu = R"(
trajectory: {axes: {duration: 10}, experiment: {duration: 20}}
rates: {imu: 1000, camera: 2}
imu: {gyro_noise_density: 0, accel_noise_density: 0, accel_M: [1, 0, 1, 0, 0, 1], gyro_M: [1, 0, 0, 0, 1, 0, 0, 0, 1],
      accel_bias: [0, 0, 0], gyro_bias: [0, 0, 0]}
)";

struct NavState {
  Eigen::Quaterniond q;  // R_base_imu
  Eigen::Vector3d v, p;  // velocity and position of the IMU origin in base
};

// d/dt (q, v, p) = (q (0, w/2), R(q) f + g, v).
void Derivative(const NavState& s,
                const Eigen::Vector3d& w,
                const Eigen::Vector3d& f,
                const Eigen::Vector3d& g,
                Eigen::Vector4d* dq,
                Eigen::Vector3d* dv,
                Eigen::Vector3d* dp) {
  const Eigen::Quaterniond wq(0.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z());
  *dq = (s.q * wq).coeffs();
  *dv = s.q.normalized() * f + g;
  *dp = s.v;
}

NavState Step(
    const NavState& s, double k, const Eigen::Vector4d& dq, const Eigen::Vector3d& dv, const Eigen::Vector3d& dp) {
  NavState o;
  o.q.coeffs() = s.q.coeffs() + k * dq;
  o.v = s.v + k * dv;
  o.p = s.p + k * dp;
  return o;
}

// Classical RK4 over samples k, k+1, k+2 (step h = 2 sample periods, midpoint = sample k+1).
void IntegrateAndCompare(const SimOutput& sim, double t_from, double t_to, double* max_rot_deg, double* max_pos_m) {
  const SimTruth& truth = sim.truth_model;
  const Pose T_tool_imu = PoseOf(truth.T_tool_cam) * PoseOf(truth.T_cam_imu);
  const Eigen::Vector3d g(truth.gravity[0], truth.gravity[1], truth.gravity[2]);
  const auto& imu = sim.dataset.imu;
  size_t k0 = 0;
  while (k0 < imu.size() && RobotTime(truth, imu[k0].stamp_ns) < t_from) ++k0;
  ASSERT_LT(k0 + 10, imu.size());
  // Initial state from the truth: R_base_imu, p_base_imu, and v = v_tool + R (w x r).
  const ToolState s0 = sim.trajectory.Evaluate(RobotTime(truth, imu[k0].stamp_ns));
  NavState x;
  x.q = s0.T_base_tool.q * T_tool_imu.q;
  x.p = s0.T_base_tool * T_tool_imu.p;
  x.v = s0.v_base + s0.T_base_tool.q * s0.w_tool.cross(T_tool_imu.p);
  *max_rot_deg = *max_pos_m = 0.0;
  int steps = 0;
  for (size_t k = k0; k + 2 < imu.size() && RobotTime(truth, imu[k + 2].stamp_ns) <= t_to; k += 2) {
    const double h = (imu[k + 2].stamp_ns - imu[k].stamp_ns) * 1e-9;
    Eigen::Vector4d q1, q2, q3, q4;
    Eigen::Vector3d v1, v2, v3, v4, p1, p2, p3, p4;
    Derivative(x, imu[k].gyro, imu[k].accel, g, &q1, &v1, &p1);
    const NavState x2 = Step(x, h / 2, q1, v1, p1);
    Derivative(x2, imu[k + 1].gyro, imu[k + 1].accel, g, &q2, &v2, &p2);
    const NavState x3 = Step(x, h / 2, q2, v2, p2);
    Derivative(x3, imu[k + 1].gyro, imu[k + 1].accel, g, &q3, &v3, &p3);
    const NavState x4 = Step(x, h, q3, v3, p3);
    Derivative(x4, imu[k + 2].gyro, imu[k + 2].accel, g, &q4, &v4, &p4);
    x.q.coeffs() += h / 6 * (q1 + 2 * q2 + 2 * q3 + q4);
    x.q.normalize();
    x.v += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
    x.p += h / 6 * (p1 + 2 * p2 + 2 * p3 + p4);
    ++steps;
    const Pose truth_imu = sim.trajectory.Evaluate(RobotTime(truth, imu[k + 2].stamp_ns)).T_base_tool * T_tool_imu;
    *max_rot_deg = std::max(*max_rot_deg, RotationErrorLeft(truth_imu.q, x.q).norm() * 180.0 / M_PI);
    *max_pos_m = std::max(*max_pos_m, (truth_imu.p - x.p).norm());
  }
  EXPECT_GT(steps * 2 * 1e-3, 0.99 * (t_to - t_from));
}

TEST(Simulator, StrapdownIntegrationOfTheImuReproducesThePoses) {
  const SimOutput sim = Simulate(FromString(kIdealImu));
  const auto prot = sim.dataset.protocol;
  ASSERT_EQ(prot.back().kind, "experiment");
  struct Window {
    const char* what;
    double from;
  };
  // 10 s of the experiment, and the first 10 s of motion (time-sync sine with its ramps, still, x axis start).
  for (const Window w : {Window{"experiment", prot.back().start + 3.0}, Window{"start of motion", -0.5}}) {
    double rot_deg, pos_m;
    IntegrateAndCompare(sim, w.from, w.from + 10.0, &rot_deg, &pos_m);
    std::printf("strapdown over 10 s (%s): max orientation error %.3g deg, max position error %.3g m\n", w.what,
                rot_deg, pos_m);
    EXPECT_LT(rot_deg, 0.01) << w.what;
    EXPECT_LT(pos_m, 1e-3) << w.what;
  }
}

TEST(Simulator, ImuNoiseHasTheConfiguredDensity) {
  SimConfig noisy = LoadSimConfig(kShort);
  noisy.quiet = true;
  SimConfig clean = noisy;
  clean.gyro_noise_density = clean.accel_noise_density = 0.0;
  const SimOutput a = Simulate(noisy), b = Simulate(clean);
  ASSERT_EQ(a.dataset.imu.size(), b.dataset.imu.size());
  double sg = 0, sa = 0;
  const size_t n = a.dataset.imu.size();
  for (size_t i = 0; i < n; ++i) {
    sg += (a.dataset.imu[i].gyro - b.dataset.imu[i].gyro).squaredNorm();
    sa += (a.dataset.imu[i].accel - b.dataset.imu[i].accel).squaredNorm();
  }
  const double expected_g = noisy.gyro_noise_density * std::sqrt(noisy.imu_rate);
  const double expected_a = noisy.accel_noise_density * std::sqrt(noisy.imu_rate);
  EXPECT_NEAR(std::sqrt(sg / (3 * n)), expected_g, 0.02 * expected_g);
  EXPECT_NEAR(std::sqrt(sa / (3 * n)), expected_a, 0.02 * expected_a);
}

// Noise-free corners are exactly project(intrinsics, T_cam_target(t) X) with t = t_c - latency + offset, and the
// robot poses exactly T_base_tool at their stamps; the IMU exactly PredictImu at t_i + offset.
TEST(Simulator, MeasurementsFollowTheDesignModels) {
  SimConfig c = FromString(R"(
trajectory: {axes: {duration: 10}, experiment: {duration: 20}}
camera: {corner_noise: 0}
robot: {position_noise: 0, rotation_noise: 0}
truth: {clock.camera_latency: 0.013, clock.drift: 2.0e-5}
)");
  c.gyro_noise_density = c.accel_noise_density = 0.0;
  const SimOutput sim = Simulate(c);
  const SimTruth& t = sim.truth_model;
  EXPECT_DOUBLE_EQ(t.camera_latency, 0.013);
  const Pose T_tool_cam = PoseOf(t.T_tool_cam), T_base_target = PoseOf(t.T_base_target),
             T_cam_imu = PoseOf(t.T_cam_imu);
  for (size_t i = 0; i < sim.dataset.images.size(); i += 97) {
    const ImageObs& im = sim.dataset.images[i];
    const double t_true = im.stamp_ns * 1e-9 - t.camera_latency, first = -c.pc_lead - t.clock_offset;
    const double tr = t_true + t.clock_offset + t.clock_drift * (t_true - first);
    const Pose T_cam_target = (sim.trajectory.Evaluate(tr).T_base_tool * T_tool_cam).Inverse() * T_base_target;
    for (size_t j = 0; j < im.ids.size(); ++j) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(Project(c.lens, t.intrinsics, Eigen::Vector3d(T_cam_target * sim.dataset.target.points[im.ids[j]]),
                          uv.data()));
      EXPECT_LT((uv - im.uv[j]).norm(), 1e-9);
    }
  }
  for (size_t i = 0; i < sim.dataset.robot.size(); i += 101) {
    const RobotPose& rp = sim.dataset.robot[i];
    const Pose T = sim.trajectory.Evaluate(rp.stamp_ns * 1e-9).T_base_tool;
    EXPECT_LT((T.p - rp.T_base_tool.p).norm(), 1e-15);
    EXPECT_LT(RotationErrorLeft(T.q, rp.T_base_tool.q).norm(), 1e-15);
  }
  const Eigen::Vector3d g(t.gravity);
  for (size_t i = 0; i < sim.dataset.imu.size(); i += 211) {
    const ImuSample& s = sim.dataset.imu[i];
    const ToolState st = sim.trajectory.Evaluate(RobotTime(t, s.stamp_ns));
    Eigen::Vector3d gyro, accel;
    PredictImu<double>(st.T_base_tool.R(), st.a_base, st.w_tool, st.alpha_tool, T_tool_cam.R(), T_tool_cam.p,
                       T_cam_imu.R(), T_cam_imu.p, GyroMatrix(t.gyro_M), Eigen::Vector3d(t.gyro_bias),
                       AccelMatrix(t.accel_M), Eigen::Vector3d(t.accel_bias), g, &gyro, &accel);
    EXPECT_LT((gyro - s.gyro).norm(), 1e-15);
    EXPECT_LT((accel - s.accel).norm(), 1e-13);
  }
  // Clock: the robot's t = 0 (motion start) is preceded by pc_lead s of PC logging.
  EXPECT_NEAR(RobotTime(t, sim.dataset.imu.front().stamp_ns), -c.pc_lead, 1e-9);
  EXPECT_EQ(sim.dataset.robot.front().stamp_ns, 0);
  // The camera keeps the target in view during the whole program.
  EXPECT_GT(sim.dataset.images.size(), 0.99 * (sim.trajectory.duration() + c.pc_lead + c.pc_tail) * c.camera_rate);
}

TEST(Simulator, SameSeedGivesTheSameDatasetAndAnotherSeedOtherNoise) {
  SimConfig c = LoadSimConfig(kShort);
  c.quiet = true;
  const SimOutput a = Simulate(c), b = Simulate(c);
  c.seed = 2;
  const SimOutput d = Simulate(c);
  ASSERT_EQ(a.dataset.imu.size(), b.dataset.imu.size());
  ASSERT_EQ(a.dataset.images.size(), b.dataset.images.size());
  ASSERT_EQ(a.dataset.robot.size(), b.dataset.robot.size());
  for (size_t i = 0; i < a.dataset.imu.size(); ++i) {
    ASSERT_EQ(a.dataset.imu[i].stamp_ns, b.dataset.imu[i].stamp_ns);
    ASSERT_EQ(a.dataset.imu[i].gyro, b.dataset.imu[i].gyro);
    ASSERT_EQ(a.dataset.imu[i].accel, b.dataset.imu[i].accel);
  }
  for (size_t i = 0; i < a.dataset.images.size(); ++i) {
    ASSERT_EQ(a.dataset.images[i].ids, b.dataset.images[i].ids);
    for (size_t j = 0; j < a.dataset.images[i].uv.size(); ++j)
      ASSERT_EQ(a.dataset.images[i].uv[j], b.dataset.images[i].uv[j]);
  }
  for (size_t i = 0; i < a.dataset.robot.size(); ++i) {
    ASSERT_EQ(a.dataset.robot[i].T_base_tool.p, b.dataset.robot[i].T_base_tool.p);
    ASSERT_EQ(a.dataset.robot[i].T_base_tool.q.coeffs(), b.dataset.robot[i].T_base_tool.q.coeffs());
  }
  ASSERT_EQ(a.dataset.marks[0].measured_in_base, b.dataset.marks[0].measured_in_base);
  // Another seed: same stamps, other noise in every stream.
  ASSERT_EQ(a.dataset.imu.size(), d.dataset.imu.size());
  EXPECT_EQ(a.dataset.imu[100].stamp_ns, d.dataset.imu[100].stamp_ns);
  EXPECT_NE(a.dataset.imu[100].gyro, d.dataset.imu[100].gyro);
  EXPECT_NE(a.dataset.robot[100].T_base_tool.p, d.dataset.robot[100].T_base_tool.p);
  EXPECT_NE(a.dataset.images[100].uv[0], d.dataset.images[100].uv[0]);
  EXPECT_NE(a.dataset.marks[0].measured_in_base, d.dataset.marks[0].measured_in_base);
  // Truth does not depend on the seed.
  for (size_t i = 0; i < a.truth.size(); ++i) EXPECT_EQ(a.truth[i].value, d.truth[i].value);
}

TEST(Simulator, TruthOverridesTakeEffect) {
  const SimOutput base = Simulate(FromString("trajectory: {axes: {duration: 2}, experiment: {duration: 2}}\n"));
  const SimOutput over = Simulate(FromString(R"(
trajectory: {axes: {duration: 2}, experiment: {duration: 2}}
truth: {clock.offset: -2.5, T_cam_imu.tz: -0.11, camera.fx: 700, gravity.x: 0.05}
)"));
  auto value = [](const SimOutput& s, const std::string& n) {
    for (const auto& t : s.truth)
      if (t.name == n) return t.value;
    ADD_FAILURE() << "no truth " << n;
    return 0.0;
  };
  EXPECT_EQ(value(over, "clock.offset"), -2.5);
  EXPECT_EQ(value(over, "T_cam_imu.tz"), -0.11);
  EXPECT_EQ(value(over, "camera.fx"), 700.0);
  EXPECT_EQ(value(over, "gravity.x"), 0.05);
  EXPECT_EQ(value(base, "clock.offset"), -3.7);
  // Effects: PC stamps start pc_lead before the motion on the new clock; other lever arm, focal length, gravity.
  EXPECT_EQ(over.dataset.imu.front().stamp_ns, 1000000000);  // (-1.5 + 2.5) s
  EXPECT_EQ(base.dataset.imu.front().stamp_ns, 2200000000);  // (-1.5 + 3.7) s
  EXPECT_NEAR(over.dataset.gravity_magnitude,
              std::sqrt(0.05 * 0.05 + base.dataset.gravity_magnitude * base.dataset.gravity_magnitude), 1e-3);
  // Same physical instant (robot time 0.5 s): the image of corner 0 moved away from the centre with fx 700.
  EXPECT_NE(over.dataset.images[45].uv[0], base.dataset.images[45].uv[0]);
  // All 54 DESIGN.md names of a pinhole-radtan truth, units included.
  EXPECT_EQ(base.truth.size(), 9u + 18u + 6u + 9u + 6u + 3u + 3u);
  for (const auto& t : base.truth) EXPECT_FALSE(t.unit.empty()) << t.name;
}

TEST(Simulator, RejectsUnknownTruthNamesAndKeysNamingFileAndKey) {
  try {
    FromString("truth: {clock.ofset: -2.5}\n");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("test.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truth.clock.ofset"), std::string::npos) << e.what();
  }
  try {
    FromString("camera:\n  widht: 100\n");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera.widht"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(FromString("rates: {imu: -200}\n"), InputError);
  EXPECT_THROW(FromString("motion: wobbly\n"), InputError);
  EXPECT_THROW(FromString("imu: {accel_M: [1, 0, 1]}\n"), InputError);
  EXPECT_THROW(LoadSimConfig("/nonexistent/sim.yaml"), InputError);
}

TEST(Simulator, DropsCornersOutsideTheImage) {
  // A small sensor close to the board: many corners fall outside; noise off so the visible set is exact.
  SimConfig c = FromString(R"(
trajectory: {axes: {duration: 10}, experiment: {duration: 10}, home_height: 0.45}
camera: {width: 640, height: 480, cx: 319.5, cy: 239.5, corner_noise: 0, min_corners: 1}
)");
  const SimOutput sim = Simulate(c);
  const SimTruth& t = sim.truth_model;
  const Pose T_tool_cam = PoseOf(t.T_tool_cam), T_base_target = PoseOf(t.T_base_target);
  size_t partial = 0, total_dropped = 0;
  for (const ImageObs& im : sim.dataset.images) {
    const double tr = RobotTime(t, im.stamp_ns);
    const Pose T_cam_target = (sim.trajectory.Evaluate(tr).T_base_tool * T_tool_cam).Inverse() * T_base_target;
    size_t expected = 0;
    for (const Eigen::Vector3d& X : sim.dataset.target.points) {
      Eigen::Vector2d uv;
      if (Project(c.lens, t.intrinsics, Eigen::Vector3d(T_cam_target * X), uv.data()) && uv.x() >= 0 &&
          uv.x() <= c.width - 1 && uv.y() >= 0 && uv.y() <= c.height - 1)
        ++expected;
    }
    EXPECT_EQ(im.ids.size(), expected);
    for (const Eigen::Vector2d& uv : im.uv) {
      EXPECT_GE(uv.x(), 0.0);
      EXPECT_LE(uv.x(), c.width - 1.0);
      EXPECT_GE(uv.y(), 0.0);
      EXPECT_LE(uv.y(), c.height - 1.0);
    }
    if (im.ids.size() < sim.dataset.target.points.size()) ++partial;
    total_dropped += sim.dataset.target.points.size() - im.ids.size();
  }
  EXPECT_GT(partial, sim.dataset.images.size() / 10);
  EXPECT_GT(total_dropped, 1000u);
}

TEST(Simulator, OutliersAreGrossAndInsideTheImage) {
  SimConfig c = FromString(R"(
trajectory: {axes: {duration: 2}, experiment: {duration: 2}}
camera: {corner_noise: 0}
outliers: {corner_fraction: 0.05, imu_fraction: 0.01}
)");
  SimConfig clean = c;
  clean.corner_outlier_fraction = clean.imu_outlier_fraction = 0.0;
  const SimOutput a = Simulate(c), b = Simulate(clean);
  size_t n = 0, bad = 0;
  ASSERT_EQ(a.dataset.images.size(), b.dataset.images.size());
  for (size_t i = 0; i < a.dataset.images.size(); ++i) {
    ASSERT_EQ(a.dataset.images[i].ids, b.dataset.images[i].ids);
    for (size_t j = 0; j < a.dataset.images[i].uv.size(); ++j, ++n) {
      const double d = (a.dataset.images[i].uv[j] - b.dataset.images[i].uv[j]).norm();
      if (d > 0) {
        ++bad;
        EXPECT_GE(d, c.corner_outlier_min_px - 1e-9);
      }
    }
  }
  EXPECT_NEAR(static_cast<double>(bad) / n, 0.05, 0.01);
}

TEST(Simulator, EffectiveConfigurationReadsBackToTheSameDataset) {
  SimConfig c = LoadSimConfig(kShort);
  c.quiet = true;
  c.truth_overrides.emplace_back("clock.offset", -2.0);
  const std::string yaml = SimConfigToYaml(c);
  SimConfig back = ParseSimConfig(YamlMap::LoadString(yaml, "simulation.yaml"));
  back.quiet = true;
  const SimOutput a = Simulate(c), b = Simulate(back);
  ASSERT_EQ(a.dataset.imu.size(), b.dataset.imu.size());
  EXPECT_EQ(a.dataset.imu.back().accel, b.dataset.imu.back().accel);
  EXPECT_EQ(a.dataset.images.back().uv.back(), b.dataset.images.back().uv.back());
  for (size_t i = 0; i < a.truth.size(); ++i) EXPECT_EQ(a.truth[i].value, b.truth[i].value) << a.truth[i].name;
}

TEST(Simulator, DefaultConfigIsTheFullExperimentAndEveryKeyHasADefault) {
  const SimConfig file = LoadSimConfig(kFull);
  const SimConfig empty = FromString("{}\n");
  // The documented file only writes out the defaults.
  EXPECT_EQ(SimConfigToYaml(file), SimConfigToYaml(empty));
  const SimTrajectory traj(empty.trajectory, HomePose(empty, empty.nominal));
  EXPECT_NEAR(traj.duration(), 430.0, 5.0);
}

int Shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(SimulateCommand, ShortConfigSimulatesAndValidates) {
  const fs::path out = fs::path(testing::TempDir()) / ("rigcal_sim_short_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string bin = RIGCAL_BINARY;
  ASSERT_EQ(Shell(bin + " simulate " + kShort + " --out " + out.string() + " --seed 7 --quiet > /dev/null"), 0);
  for (const char* f :
       {"problem.yaml", "imu0.csv", "robot_poses.csv", "cam0_corners.csv", "ground_truth.yaml", "simulation.yaml"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::vector<TruthValue> truth = ReadTruth((out / "ground_truth.yaml").string());
  EXPECT_EQ(truth.size(), 54u);
  const Dataset ds = LoadDataset((out / "problem.yaml").string());
  EXPECT_GT(ds.imu.size(), 1000u);
  EXPECT_GT(ds.images.size(), 1000u);
  EXPECT_EQ(ds.protocol.size(), 15u);
  EXPECT_EQ(ds.marks.size(), 2u);
  // The effective configuration records the seed given on the command line.
  EXPECT_EQ(LoadSimConfig((out / "simulation.yaml").string()).seed, 7u);
  if (Shell(bin + " --help | grep -q '^  validate'") == 0) {
    EXPECT_EQ(Shell(bin + " validate " + (out / "problem.yaml").string() + " > /dev/null"), 0);
  }
  // Bad input: exit status 2 and nothing written.
  const fs::path bad_cfg = out.string() + "_bad.yaml";
  std::ofstream(bad_cfg) << "truth: {T_cam_imu.tw: 1}\n";
  const fs::path bad_out = out.string() + "_bad_out";
  EXPECT_EQ(Shell(bin + " simulate " + bad_cfg.string() + " --out " + bad_out.string() + " 2> /dev/null"), 2);
  EXPECT_FALSE(fs::exists(bad_out));
  fs::remove_all(out);
  fs::remove(bad_cfg);
}

}  // namespace
}  // namespace rigcal
