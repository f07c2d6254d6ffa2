// The degenerate: block of the joint configuration: defaults, values read, and bad values or keys stopped with the
// file, the line and the key named (exit status 2 in the command).
#include <gtest/gtest.h>

#include "../io/test_dataset.h"
#include "rigcal/core/error.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {
namespace {

std::string Write(const std::string& body) {
  const std::string dir = testing_io::MakeTempDir();
  const std::string path = dir + "/joint.yaml";
  testing_io::WriteText(path, "format: rigcal-joint-1\n" + body);
  return path;
}

// The message of the InputError that loading `body` raises ("" if none).
std::string Error(const std::string& body) {
  try {
    LoadJointConfig(Write(body));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JointConfigDegenerate, DefaultsAndValues) {
  const JointConfig d = LoadJointConfig("");
  EXPECT_EQ(d.degenerate_action, "fix");
  EXPECT_DOUBLE_EQ(d.degenerate_ratio, 1e-6);
  EXPECT_DOUBLE_EQ(d.degenerate_weak_factor, 3.0);
  const JointConfig c =
      LoadJointConfig(Write("degenerate:\n  action: prior\n  prior_scale: 2.0\n  ratio: 1.0e-7\n  weak_factor: 0\n"));
  EXPECT_EQ(c.degenerate_action, "prior");
  EXPECT_DOUBLE_EQ(c.degenerate_prior_scale, 2.0);
  EXPECT_DOUBLE_EQ(c.degenerate_ratio, 1e-7);
  EXPECT_DOUBLE_EQ(c.degenerate_weak_factor, 0.0);
}

TEST(JointConfigDegenerate, BadValuesNameTheFileLineAndKey) {
  const std::string neg = Error("degenerate:\n  weak_factor: -1\n");
  EXPECT_NE(neg.find("joint.yaml"), std::string::npos) << neg;
  EXPECT_NE(neg.find("weak_factor"), std::string::npos) << neg;
  EXPECT_NE(neg.find("line 3"), std::string::npos) << neg;
  EXPECT_NE(Error("degenerate:\n  weak_factor: .nan\n").find("weak_factor"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  weak_factor: lots\n").find("weak_factor"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  action: maybe\n").find("action"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  ratio: 2\n").find("ratio"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  wek_factor: 3\n").find("wek_factor"), std::string::npos);
}

// The solve's speed keys (README, Speed): solver.warm_trust_region, loss_free_start_ratio, loss_free_trust_region
// and intermediate_function_tolerance.
TEST(JointConfigSolver, SpeedKeysDefaultsValuesAndBadValues) {
  const JointConfig d = LoadJointConfig("");
  EXPECT_DOUBLE_EQ(d.warm_trust_region, 1e8);
  EXPECT_DOUBLE_EQ(d.loss_free_start_ratio, 3.0);
  EXPECT_DOUBLE_EQ(d.loss_free_trust_region, 1e8);
  EXPECT_DOUBLE_EQ(d.intermediate_function_tolerance, 1e-6);
  EXPECT_EQ(d.engine, "banded");
  EXPECT_EQ(LoadJointConfig(Write("solver:\n  engine: ceres\n")).engine, "ceres");
  const std::string bad_engine = Error("solver:\n  engine: gauss\n");
  EXPECT_NE(bad_engine.find("engine"), std::string::npos) << bad_engine;
  EXPECT_NE(bad_engine.find("line 3"), std::string::npos) << bad_engine;
  const JointConfig c = LoadJointConfig(Write(
      "solver:\n  warm_trust_region: 1.0e4\n  loss_free_start_ratio: 0\n  intermediate_function_tolerance: 1.0e-8\n"));
  EXPECT_DOUBLE_EQ(c.warm_trust_region, 1e4);
  EXPECT_DOUBLE_EQ(c.loss_free_start_ratio, 0.0);
  EXPECT_DOUBLE_EQ(c.intermediate_function_tolerance, 1e-8);
  EXPECT_DOUBLE_EQ(LoadJointConfig(Write("solver:\n  loss_free_trust_region: 1.0e4\n")).loss_free_trust_region, 1e4);
  const std::string bad_lf = Error("solver:\n  loss_free_trust_region: 1.0e20\n");
  EXPECT_NE(bad_lf.find("loss_free_trust_region"), std::string::npos) << bad_lf;
  EXPECT_NE(bad_lf.find("line 3"), std::string::npos) << bad_lf;
  EXPECT_NE(Error("solver:\n  loss_free_trust_region: .nan\n").find("loss_free_trust_region"), std::string::npos);
  const std::string bad = Error("solver:\n  warm_trust_region: 0.5\n");
  EXPECT_NE(bad.find("warm_trust_region"), std::string::npos) << bad;
  EXPECT_NE(bad.find("line 3"), std::string::npos) << bad;
  EXPECT_NE(Error("solver:\n  loss_free_start_ratio: 0.5\n").find("loss_free_start_ratio"), std::string::npos);
  EXPECT_NE(Error("solver:\n  loss_free_start_ratio: .inf\n").find("loss_free_start_ratio"), std::string::npos);
  EXPECT_NE(Error("solver:\n  intermediate_function_tolerance: 0\n").find("intermediate_function_tolerance"),
            std::string::npos);
  EXPECT_NE(Error("solver:\n  intermediate_function_tolerance: .nan\n").find("intermediate_function_tolerance"),
            std::string::npos);
}

// imu_bias: and variance_components: (README, IMU biases as random walks; Noise estimated from the data).
TEST(JointConfigBiasAndNoise, DefaultsValuesAndBadValues) {
  const JointConfig d = LoadJointConfig("");
  EXPECT_EQ(d.bias_model, "auto");
  EXPECT_DOUBLE_EQ(d.bias_knot_spacing, 1.0);
  EXPECT_TRUE(d.estimate_variance);
  EXPECT_FALSE(d.estimate_walk_variance);
  const JointConfig c = LoadJointConfig(
      Write("imu_bias:\n  model: random_walk\n  knot_spacing: 2.5\nvariance_components:\n  estimate: false\n"
            "  walk_densities: true\n  max_rounds: 3\n  tolerance: 0.1\n  probes: 4\n"));
  EXPECT_EQ(c.bias_model, "random_walk");
  EXPECT_DOUBLE_EQ(c.bias_knot_spacing, 2.5);
  EXPECT_FALSE(c.estimate_variance);
  EXPECT_TRUE(c.estimate_walk_variance);
  EXPECT_EQ(c.variance_max_rounds, 3);
  EXPECT_DOUBLE_EQ(c.variance_tolerance, 0.1);
  EXPECT_EQ(c.variance_probes, 4);
  const std::string bad = Error("imu_bias:\n  model: spline\n");
  EXPECT_NE(bad.find("joint.yaml"), std::string::npos) << bad;
  EXPECT_NE(bad.find("line 3"), std::string::npos) << bad;
  EXPECT_NE(bad.find("model"), std::string::npos) << bad;
  EXPECT_NE(Error("imu_bias:\n  knot_spacing: 0\n").find("knot_spacing"), std::string::npos);
  EXPECT_NE(Error("imu_bias:\n  knot_spacing: .inf\n").find("knot_spacing"), std::string::npos);
  EXPECT_NE(Error("imu_bias:\n  knots: 3\n").find("knots"), std::string::npos);
  EXPECT_NE(Error("variance_components:\n  tolerance: 1.5\n").find("tolerance"), std::string::npos);
  EXPECT_NE(Error("variance_components:\n  max_rounds: 0\n").find("max_rounds"), std::string::npos);
  EXPECT_NE(Error("variance_components:\n  probes: -2\n").find("probes"), std::string::npos);
  EXPECT_NE(Error("variance_components:\n  estimate: sometimes\n").find("estimate"), std::string::npos);
}

// covariance: time_correlation (README, Sigmas under errors correlated in time) and the eye-to-hand names of the
// pose blocks (calib_state.h: the slots' configuration names).
TEST(JointConfigCovarianceAndRig, TimeCorrelationKeysAndEyeToHandBlockNames) {
  const JointConfig d = LoadJointConfig("");
  EXPECT_TRUE(d.time_correlation);
  EXPECT_DOUBLE_EQ(d.correlation_bin_s, 1.0);
  EXPECT_EQ(d.correlation_lags, 4);
  const JointConfig c =
      LoadJointConfig(Write("covariance:\n  time_correlation: false\n  correlation_bin: 2.5\n  correlation_lags: 2\n"));
  EXPECT_FALSE(c.time_correlation);
  EXPECT_DOUBLE_EQ(c.correlation_bin_s, 2.5);
  EXPECT_EQ(c.correlation_lags, 2);
  EXPECT_NE(Error("covariance:\n  correlation_bin: 0\n").find("correlation_bin"), std::string::npos);
  EXPECT_NE(Error("covariance:\n  correlation_lags: -1\n").find("correlation_lags"), std::string::npos);
  // A bin far below any sensor's sample spacing would make billions of bins (an int overflow): refused.
  EXPECT_NE(Error("covariance:\n  correlation_bin: 1.0e-300\n").find("correlation_bin"), std::string::npos);
  EXPECT_NE(Error("covariance:\n  time_correlation: maybe\n").find("time_correlation"), std::string::npos);
  // T_base_cam / T_tool_target / T_target_imu select the same blocks as T_tool_cam / T_base_target / T_cam_imu.
  const JointConfig e = LoadJointConfig(
      Write("blocks:\n  T_base_cam: fixed\n  T_target_imu.translation: fixed\nnominal:\n  T_tool_target.translation: "
            "[0.1, 0.2, 0.3]\n"));
  EXPECT_EQ(e.blocks.tool_cam_rotation.mode, BlockMode::kFixed);
  EXPECT_EQ(e.blocks.tool_cam_translation.mode, BlockMode::kFixed);
  EXPECT_EQ(e.blocks.cam_imu_translation.mode, BlockMode::kFixed);
  EXPECT_NE(e.blocks.cam_imu_rotation.mode, BlockMode::kFixed);
  ASSERT_TRUE(e.blocks.base_target_translation.nominal);
  EXPECT_DOUBLE_EQ((*e.blocks.base_target_translation.nominal)[2], 0.3);
  EXPECT_NE(Error("blocks:\n  T_base_camera: fixed\n").find("T_base_camera"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
