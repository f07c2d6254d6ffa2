// End-to-end tests of the joint solver on simulated data with ground truth the
// solver never sees, and the Schur covariance against ceres::Covariance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include "engine_compare.h"
#include "rigcal/core/lie.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/joint_solver.h"

namespace rigcal {
namespace {

const std::string kTiny = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";

std::map<std::string, double> TruthMap(const std::vector<TruthValue>& truth) {
  std::map<std::string, double> m;
  for (const auto& t : truth) m[t.name] = t.value;
  return m;
}

// Error truth - estimate per named scalar; rotations as phi = Log(R_true R_est^T) (DESIGN.md).
std::map<std::string, double> Errors(const Result& r, const std::map<std::string, double>& truth) {
  std::map<std::string, double> err;
  auto value = [&](const std::string& n) { return r.Find(n)->value; };
  for (const auto& e : r.estimates) {
    if (!truth.count(e.name)) continue;
    const std::string comp = e.name.substr(e.name.rfind('.') + 1);
    const std::string grp = e.name.substr(0, e.name.rfind('.'));
    if (comp == "rx" || comp == "ry" || comp == "rz") {
      const Eigen::Quaterniond qt = ExpQ(Eigen::Vector3d(truth.at(grp + ".rx"), truth.at(grp + ".ry"), truth.at(grp + ".rz")));
      const Eigen::Quaterniond qe = ExpQ(Eigen::Vector3d(value(grp + ".rx"), value(grp + ".ry"), value(grp + ".rz")));
      err[e.name] = RotationErrorLeft(qt, qe)[comp[1] - 'x'];
    } else {
      err[e.name] = truth.at(e.name) - e.value;
    }
  }
  return err;
}

// NEES of the estimated scalars (gravity.z dropped: gravity has 2 dof).
double Nees(const Result& r, const std::map<std::string, double>& err, int* dim) {
  std::vector<int> idx;
  for (size_t i = 0; i < r.covariance_names.size(); ++i)
    if (err.count(r.covariance_names[i]) && r.covariance_names[i] != "gravity.z") idx.push_back(static_cast<int>(i));
  Eigen::VectorXd e(idx.size());
  Eigen::MatrixXd C(idx.size(), idx.size());
  for (size_t i = 0; i < idx.size(); ++i) {
    e[i] = err.at(r.covariance_names[idx[i]]);
    for (size_t j = 0; j < idx.size(); ++j) C(i, j) = r.covariance(idx[i], idx[j]);
  }
  *dim = static_cast<int>(idx.size());
  return e.dot(C.ldlt().solve(e));
}

SimConfig TinyConfig(uint64_t seed) {
  SimConfig c = LoadSimConfig(kTiny);
  c.seed = seed;
  c.quiet = true;
  return c;
}

JointConfig QuietConfig() {
  JointConfig c = LoadJointConfig("");
  c.quiet = true;
  return c;
}

// One dataset solved with the shipped configuration, the time-correlation check off (the model's covariance) and on.
std::pair<JointOutput, JointOutput> SolveWithoutAndWithTimeCorrelation(const Dataset& d) {
  JointConfig c = QuietConfig();
  c.time_correlation = false;
  JointOutput off = SolveJoint(d, c);
  c.time_correlation = true;
  return {std::move(off), SolveJoint(d, c)};
}

TEST(JointSolver, RecoversTheTruthOfATinySeedExperimentWithinItsSigmas) {
  const SimOutput sim = Simulate(TinyConfig(7));
  const JointOutput out = SolveJoint(sim.dataset, QuietConfig());
  const auto truth = TruthMap(sim.truth);
  const auto err = Errors(out.result, truth);
  int checked = 0;
  for (const auto& e : out.result.estimates) {
    if (!e.sigma || !err.count(e.name)) continue;
    EXPECT_LT(std::abs(err.at(e.name)), 4.5 * *e.sigma) << e.name << " err " << err.at(e.name) << " sigma " << *e.sigma;
    ++checked;
  }
  EXPECT_GE(checked, 50);
  int dim = 0;
  const double nees = Nees(out.result, err, &dim);
  // 99.9 % chi-square quantile for ~50 dof is about 86.7; 0.1 % quantile about 23.
  EXPECT_GT(dim, 45);
  EXPECT_LT(nees, 90.0) << "dim " << dim;
  EXPECT_GT(nees, 15.0) << "sigmas far too large? dim " << dim;
  // White noise: the time-correlation check scales no group's noise (3 standard errors: 0.1 % by chance).
  ASSERT_TRUE(out.result.extra["time_correlation"]);
  EXPECT_FALSE(out.result.extra["time_correlation"]["solved_again"].as<bool>());
  for (const auto& g : out.result.extra["time_correlation"]["groups"])
    EXPECT_EQ(g.second["noise_factor"].as<double>(), 1.0) << g.first.as<std::string>();
  // Absolute accuracy on what matters most.
  EXPECT_LT(std::abs(err.at("clock.offset")), 0.5e-3);
  for (const char* n : {"T_cam_imu.tx", "T_cam_imu.ty", "T_cam_imu.tz"}) EXPECT_LT(std::abs(err.at(n)), 5e-3) << n;
}

// The two engines of solver.engine on one tiny seed experiment (51 calibration columns: the banded arrow): rigcal's
// Levenberg-Marquardt (problem/lm.h, the default) and Ceres's SPARSE_NORMAL_CHOLESKY take the same steps, so every
// estimate agrees within 1e-6 of its sigma and every sigma within 1e-6, in the same number of iterations.
TEST(JointSolver, TheBandedEngineTakesCeresStepsToTheSameSolution) {
  const SimOutput sim = Simulate(TinyConfig(8));
  JointConfig c = QuietConfig();
  ASSERT_EQ(c.engine, "banded");
  const JointOutput a = SolveJoint(sim.dataset, c);
  c.engine = "ceres";
  const JointOutput b = SolveJoint(sim.dataset, c);
  const int compared = ExpectSameEstimates(a.result, b.result, 1e-6);
  EXPECT_GE(compared, 50);
  EXPECT_EQ(a.result.solver["iterations"].as<int>(), b.result.solver["iterations"].as<int>());
  EXPECT_NEAR(a.result.solver["final_cost"].as<double>(), b.result.solver["final_cost"].as<double>(),
              1e-9 * b.result.solver["final_cost"].as<double>());
}

// Seed 70 of `montecarlo configs/sim/seed_protocol_tiny.yaml` (white noise): the per-parameter check widens two
// sigmas by chance (T_tool_cam.ry, T_base_target.rx, q just above 1 + 3 se). When their rows and columns of C were
// scaled, the NEES was 140.8 (the principal point against the camera's rotation, a combination the data pin down,
// judged 9 sigmas off); 56.9 without the check. The widening now removes information along each parameter only: the
// estimate is the same (no group scaled, nothing solved again) and the NEES can only fall.
TEST(JointSolver, WideningASigmaForTimeCorrelationMakesNoCombinationMoreCertain) {
  const SimOutput sim = Simulate(TinyConfig(70));
  const auto truth = TruthMap(sim.truth);
  const auto [model, widened] = SolveWithoutAndWithTimeCorrelation(sim.dataset);
  const YAML::Node tc = widened.result.extra["time_correlation"];
  ASSERT_TRUE(tc);
  EXPECT_FALSE(tc["solved_again"].as<bool>());
  ASSERT_GE(tc["parameters"]["widened"].as<int>(), 1) << "the case this test is about: a sigma widened by chance";
  int dim_m = 0, dim_w = 0;
  const double nees_m = Nees(model.result, Errors(model.result, truth), &dim_m);
  const double nees_w = Nees(widened.result, Errors(widened.result, truth), &dim_w);
  std::printf("seed 70: NEES %.1f with the model's covariance, %.1f with %d sigmas widened (%zu moved); dim %d\n",
              nees_m, nees_w, tc["parameters"]["widened"].as<int>(),
              tc["parameters"]["sigma_factors_with_correlated"].size(), dim_w);
  ASSERT_EQ(dim_m, dim_w);
  for (const auto& e : model.result.estimates) {
    const Estimate* w = widened.result.Find(e.name);
    ASSERT_NE(w, nullptr) << e.name;
    if (!e.sigma || !w->sigma) continue;
    EXPECT_NEAR(w->value, e.value, 1e-6 * *e.sigma) << e.name;  // the same solve (threads: equal to ~1e-12 sigma)
    EXPECT_GE(*w->sigma, *e.sigma * (1.0 - 1e-9)) << e.name;
  }
  EXPECT_LE(nees_w, nees_m * (1.0 + 1e-9));
  EXPECT_LT(nees_w, 88.0);  // 99.9 % bound of chi-square with 51 dof
  for (const auto& f : tc["parameters"]["sigma_factors"]) {
    const Estimate* w = widened.result.Find(f.first.as<std::string>());
    const Estimate* m = model.result.Find(f.first.as<std::string>());
    // A result estimate (not a knot): its sigma widened at least by the factor named (more when a parameter
    // widened before it is correlated with it).
    if (w && m && w->sigma && m->sigma)
      EXPECT_GE(*w->sigma / *m->sigma, f.second.as<double>() * (1.0 - 1e-6)) << f.first.as<std::string>();
  }
}

// Corner noise correlated over the images (each corner an AR(1) process with a 2 s correlation time, as a lens or
// target model a little off along a slowly changing view gives): the model's sigmas, which assume independent
// errors, are too small (NEES far beyond its bound); the shipped time-correlation check finds the corners' long-run
// ratio, scales their noise and solves again, and the NEES is back within its 99.9 % bound.
TEST(JointSolver, CornerNoiseCorrelatedInTimeIsFoundAndTheScaledSigmasHold) {
  SimConfig sc = TinyConfig(7);
  sc.corner_correlation_s = 2.0;
  const SimOutput sim = Simulate(sc);
  const auto truth = TruthMap(sim.truth);
  const auto [model, scaled] = SolveWithoutAndWithTimeCorrelation(sim.dataset);
  int dim_m = 0, dim_s = 0;
  const double nees_m = Nees(model.result, Errors(model.result, truth), &dim_m);
  const double nees_s = Nees(scaled.result, Errors(scaled.result, truth), &dim_s);
  const YAML::Node tc = scaled.result.extra["time_correlation"];
  const double f_corners = tc["groups"]["corners"]["noise_factor"].as<double>();
  std::printf("correlated corners: NEES %.1f with the model's sigmas, %.1f with the corners' noise x %.2f (long-run "
              "ratio %.1f, null se %.2f; gyro %.2f, accel %.2f); dim %d; fx sigma %.3f -> %.3f px\n",
              nees_m, nees_s, f_corners, tc["groups"]["corners"]["long_run_ratio"].as<double>(),
              tc["groups"]["corners"]["null_se"].as<double>(), tc["groups"]["gyro"]["long_run_ratio"].as<double>(),
              tc["groups"]["accel"]["long_run_ratio"].as<double>(), dim_s, *model.result.Find("camera.fx")->sigma,
              *scaled.result.Find("camera.fx")->sigma);
  ASSERT_EQ(dim_m, dim_s);
  EXPECT_GT(nees_m, 88.0);  // the model's sigmas do not hold (99.9 % bound of chi-square, 51 dof: 88.0)
  EXPECT_LT(nees_s, 88.0);
  EXPECT_TRUE(tc["solved_again"].as<bool>());
  EXPECT_GT(f_corners, 1.5);
  EXPECT_EQ(tc["groups"]["gyro"]["noise_factor"].as<double>(), 1.0);  // the IMU's noise is white
  EXPECT_GT(*scaled.result.Find("camera.fx")->sigma, 1.5 * *model.result.Find("camera.fx")->sigma);
}

TEST(JointSolver, FindsClockOffsetsOfTensOfSecondsWithoutAGuess) {
  for (double offset : {-45.0, 30.0}) {
    SimConfig c = TinyConfig(3);
    c.truth_overrides.push_back({"clock.offset", offset});
    const SimOutput sim = Simulate(c);
    const JointOutput out = SolveJoint(sim.dataset, QuietConfig());
    const Estimate* e = out.result.Find("clock.offset");
    ASSERT_NE(e, nullptr);
    EXPECT_NEAR(e->value, offset, 0.5e-3) << "truth " << offset;
    ASSERT_TRUE(e->sigma.has_value());
    EXPECT_LT(std::abs(e->value - offset), 4.5 * *e->sigma);
  }
}

TEST(JointSolver, EstimatesCameraLatencyAndClockDriftWhenSelected) {
  SimConfig sc = TinyConfig(9);
  sc.truth_overrides.push_back({"clock.camera_latency", 0.013});
  sc.truth_overrides.push_back({"clock.drift", 2e-5});
  const SimOutput sim = Simulate(sc);
  JointConfig c = QuietConfig();
  c.blocks.clock_camera_latency.mode = BlockMode::kEstimate;
  c.blocks.clock_drift.mode = BlockMode::kEstimate;
  const JointOutput out = SolveJoint(sim.dataset, c);
  const auto err = Errors(out.result, TruthMap(sim.truth));
  for (const char* n : {"clock.offset", "clock.drift", "clock.camera_latency"}) {
    const Estimate* e = out.result.Find(n);
    ASSERT_TRUE(e && e->sigma) << n;
    EXPECT_LT(std::abs(err.at(n)), 4.5 * *e->sigma) << n << " err " << err.at(n) << " sigma " << *e->sigma;
  }
  EXPECT_LT(std::abs(err.at("clock.camera_latency")), 0.5e-3);
  EXPECT_LT(std::abs(err.at("clock.offset")), 0.5e-3);
}

TEST(JointSolver, SchurCovarianceMatchesCeresCovariance) {
  SimConfig sc = TinyConfig(11);
  sc.trajectory.experiment_duration = 4.0;
  sc.trajectory.axis_duration = 2.0;
  const SimOutput sim = Simulate(sc);
  JointConfig c = QuietConfig();
  c.time_correlation = false;  // the model covariances compared (ceres::Covariance has no time-correlation widening)
  const JointOutput schur = SolveJoint(sim.dataset, c);
  c.covariance_method = "ceres";
  const JointOutput ref = SolveJoint(sim.dataset, c);
  ASSERT_EQ(schur.result.covariance_names, ref.result.covariance_names);
  const Eigen::MatrixXd& A = schur.result.covariance;
  const Eigen::MatrixXd& B = ref.result.covariance;
  ASSERT_EQ(A.rows(), B.rows());
  // Compare in correlation-scaled form: relative to the sigmas.
  const Eigen::VectorXd d = B.diagonal().cwiseSqrt().cwiseInverse();
  const double diff = (d.asDiagonal() * (A - B) * d.asDiagonal()).cwiseAbs().maxCoeff();
  EXPECT_LT(diff, 1e-6);
}

TEST(JointSolver, RobustLossesKeepGrossOutliersOutAndWithoutThemTheyDoNot) {
  SimConfig sc = TinyConfig(5);
  sc.corner_outlier_fraction = 0.05;
  sc.imu_outlier_fraction = 0.005;
  const SimOutput sim = Simulate(sc);
  const auto truth = TruthMap(sim.truth);
  const JointOutput robust = SolveJoint(sim.dataset, QuietConfig());
  const auto er = Errors(robust.result, truth);
  JointConfig plain = QuietConfig();
  plain.camera_loss.type = LossType::kNone;
  plain.gyro_loss.type = LossType::kNone;
  plain.accel_loss.type = LossType::kNone;
  const JointOutput nonrobust = SolveJoint(sim.dataset, plain);
  const auto en = Errors(nonrobust.result, truth);
  // With robust losses: the absolute bounds hold; without: they do not.
  auto within = [](const std::map<std::string, double>& e) {
    bool ok = std::abs(e.at("clock.offset")) < 0.5e-3;
    for (const char* n : {"T_cam_imu.tx", "T_cam_imu.ty", "T_cam_imu.tz"}) ok = ok && std::abs(e.at(n)) < 5e-3;
    for (const char* n : {"T_tool_cam.tx", "T_tool_cam.ty", "T_tool_cam.tz", "T_base_target.tx", "T_base_target.ty",
                          "T_base_target.tz"})
      ok = ok && std::abs(e.at(n)) < 1e-3;
    ok = ok && std::abs(e.at("camera.fx")) < 0.65 && std::abs(e.at("camera.fy")) < 0.65;
    return ok;
  };
  EXPECT_TRUE(within(er));
  EXPECT_FALSE(within(en));
  EXPECT_GT(robust.result.residuals.at("camera").outliers, 0);
}

}  // namespace
}  // namespace rigcal
