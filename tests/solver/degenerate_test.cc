// Degenerate motion (issue 5): the tiny seed experiment re-simulated with motion that cannot determine some
// parameters. Each must end without a crash, name the motion and the parameters it cannot determine (held or
// weak), and return the others within their sigmas of the truth the solver never sees.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <set>

#include "rigcal/core/lie.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/joint_solver.h"

namespace rigcal {
namespace {

const std::string kTiny = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";

struct Case {
  SimOutput sim;
  JointOutput out;
};

// motion: the simulator's motion mode; intrinsics_prior: the intrinsics from an earlier camera calibration as a
// prior (truth + N(0, sigma), sigma 0.5 px / 1e-3 / 1e-4), for motion that cannot calibrate the camera.
Case RunCase(const std::string& motion, bool intrinsics_prior, const std::string& action = "fix",
             const std::function<void(const SimTruth&, JointConfig*)>& configure = nullptr) {
  SimConfig sc = LoadSimConfig(kTiny);
  sc.seed = 21;
  sc.quiet = true;
  sc.trajectory.motion = MotionKindFromString(motion);
  Case c{Simulate(sc), {}};
  JointConfig jc = LoadJointConfig("");
  jc.quiet = true;
  jc.max_iterations = 200;  // weakly determined directions settle slowly
  jc.degenerate_action = action;
  if (intrinsics_prior) {
    std::mt19937 rng(5);
    std::normal_distribution<double> n01;
    Eigen::VectorXd sigma(9), mean(9);
    sigma << 0.5, 0.5, 0.5, 0.5, 1e-3, 1e-3, 1e-4, 1e-4, 1e-3;
    for (int i = 0; i < 9; ++i) mean[i] = sc.EffectiveTruth().intrinsics[i] + sigma[i] * n01(rng);
    jc.blocks.intrinsics.mode = BlockMode::kPrior;
    jc.blocks.intrinsics.nominal = mean;
    jc.blocks.intrinsics.prior_sigma = sigma;
  }
  if (configure) configure(sc.EffectiveTruth(), &jc);
  c.out = SolveJoint(c.sim.dataset, jc);
  return c;
}

// Parameters the solve says it cannot determine: held before the solve, or unobservable/weak after it.
std::set<std::string> Flagged(const Result& r) {
  std::set<std::string> f;
  for (const auto& h : r.extra["observability"]["held"]) f.insert(h["name"].as<std::string>());
  for (const auto& p : r.extra["observability"]["parameters"])
    if (p["status"].as<std::string>() != "ok") f.insert(p["name"].as<std::string>());
  return f;
}

// The other parameters -- not held, not in a held parameter's undetermined direction, not resting on the held values
// (observability.tied_to_held), not unobservable or weak -- within 4.5 sigma of the truth (rotations as left
// perturbations). Returns how many were checked (printed).
int CheckWithinSigma(const Case& c) {
  std::set<std::string> excluded;
  for (const auto& h : c.out.result.extra["observability"]["held"]) {
    excluded.insert(h["name"].as<std::string>());
    for (const auto& n : h["undetermined_direction"]) excluded.insert(n.as<std::string>());
  }
  for (const auto& t : c.out.result.extra["observability"]["tied_to_held"]) excluded.insert(t["name"].as<std::string>());
  for (const auto& p : c.out.result.extra["observability"]["parameters"])
    if (p["status"].as<std::string>() != "ok") excluded.insert(p["name"].as<std::string>());
  std::map<std::string, double> truth;
  for (const auto& t : c.sim.truth) truth[t.name] = t.value;
  const Result& r = c.out.result;
  int checked = 0;
  for (const auto& e : r.estimates) {
    if (!e.sigma || !truth.count(e.name) || e.name.rfind("gravity.", 0) == 0 || excluded.count(e.name)) continue;
    const std::string comp = e.name.substr(e.name.rfind('.') + 1), grp = e.name.substr(0, e.name.rfind('.'));
    double err = truth.at(e.name) - e.value;
    if (comp == "rx" || comp == "ry" || comp == "rz") {
      auto rv = [&](const std::function<double(const std::string&)>& f) {
        return Eigen::Vector3d(f(grp + ".rx"), f(grp + ".ry"), f(grp + ".rz"));
      };
      const Eigen::Vector3d phi = RotationErrorLeft(ExpQ(rv([&](const std::string& n) { return truth.at(n); })),
                                                    ExpQ(rv([&](const std::string& n) { return r.Find(n)->value; })));
      err = phi[comp[1] - 'x'];
    }
    EXPECT_LT(std::abs(err), 4.5 * *e.sigma) << e.name << " err " << err << " sigma " << *e.sigma;
    ++checked;
  }
  std::printf("degenerate: %d parameters checked against the truth, %zu named (held, undetermined, resting on held "
              "values, weak or unobservable)\n", checked, excluded.size());
  return checked;
}

bool AnyFlagged(const std::set<std::string>& f, const std::string& prefix) {
  for (const auto& n : f)
    if (n.rfind(prefix, 0) == 0) return true;
  return false;
}

TEST(Degenerate, PureTranslationNamesTheHandEyeTranslationTheLeverArmAndTheGyroMisalignment) {
  const Case c = RunCase("pure_translation", false);
  const Result& r = c.out.result;
  EXPECT_EQ(r.extra["observability"]["motion"]["kind"].as<std::string>(), "pure_translation");
  const auto f = Flagged(r);
  EXPECT_TRUE(AnyFlagged(f, "T_tool_cam.t")) << "the hand-eye translation needs rotation";
  EXPECT_TRUE(AnyFlagged(f, "T_cam_imu.t")) << "the lever arm needs rotation";
  EXPECT_TRUE(AnyFlagged(f, "imu.gyro.M")) << "the gyro's misalignment needs rotation";
  EXPECT_GT(CheckWithinSigma(c), 15);
}

TEST(Degenerate, SingleAxisRotationNamesTheTranslationsAlongTheAxisAndWhatNeedsASecondAxis) {
  const Case c = RunCase("single_axis_rotation", true);
  const Result& r = c.out.result;
  EXPECT_EQ(r.extra["observability"]["motion"]["kind"].as<std::string>(), "single_axis_rotation");
  const auto f = Flagged(r);
  EXPECT_TRUE(AnyFlagged(f, "T_tool_cam.t")) << "the hand-eye translation along the axis";
  EXPECT_TRUE(AnyFlagged(f, "T_cam_imu.t")) << "the lever arm along the axis";
  // The rotation about the axis is a gauge of hand-eye and target: the target's position across the axis rests on
  // the held rotation.
  std::set<std::string> tied;
  for (const auto& t : r.extra["observability"]["tied_to_held"]) tied.insert(t["name"].as<std::string>());
  EXPECT_TRUE(tied.count("T_base_target.tx") || tied.count("T_base_target.ty"));
  EXPECT_GT(CheckWithinSigma(c), 12);
}

// The remedy the warnings name: nominal values with priors (CAD drawings, the IMU's datasheet) for what one rotation
// axis cannot determine. The priors' means are the truth plus noise of their sigma; the solver starts from them.
// Nothing is then undetermined, nothing is held, and every parameter is within its (marginal) sigma of the truth.
TEST(Degenerate, SingleAxisRotationWithNominalPriorsDeterminesEverythingWithinSigma) {
  auto configure = [](const SimTruth& t, JointConfig* jc) {
    std::mt19937 rng(11);
    std::normal_distribution<double> n01;
    auto prior = [&](BlockChoice* b, const Eigen::VectorXd& truth, const Eigen::VectorXd& sigma) {
      Eigen::VectorXd mean = truth;
      for (int i = 0; i < mean.size(); ++i) mean[i] += sigma[i] * n01(rng);
      b->mode = BlockMode::kPrior;
      b->nominal = mean;
      b->prior_sigma = sigma;
    };
    auto v3 = [](const double* p) { return Eigen::Vector3d(p[0], p[1], p[2]); };
    const Eigen::Vector3d mm1 = Eigen::Vector3d::Constant(1e-3), mm2 = Eigen::Vector3d::Constant(2e-3),
                          mm5 = Eigen::Vector3d::Constant(5e-3), deg03 = Eigen::Vector3d::Constant(0.3 * M_PI / 180),
                          deg1 = Eigen::Vector3d::Constant(M_PI / 180);
    prior(&jc->blocks.tool_cam_translation, v3(t.T_tool_cam), mm1);          // hand-eye from CAD
    prior(&jc->blocks.tool_cam_rotation, v3(t.T_tool_cam + 3), deg03);
    prior(&jc->blocks.base_target_translation, v3(t.T_base_target), mm5);    // target placement, measured
    prior(&jc->blocks.base_target_rotation, v3(t.T_base_target + 3), deg1);
    prior(&jc->blocks.cam_imu_translation, v3(t.T_cam_imu), mm2);            // IMU mounting from CAD
    prior(&jc->blocks.cam_imu_rotation, v3(t.T_cam_imu + 3), deg03);
    // The IMU's datasheet: unit scale, no misalignment, bias zero (means not drawn around the truth: nominal).
    Eigen::VectorXd ma(6), mg(9);
    ma << 1, 0, 1, 0, 0, 1;
    mg << 1, 0, 0, 0, 1, 0, 0, 0, 1;
    for (auto [b, m] : {std::pair{&jc->blocks.accel_M, ma}, std::pair{&jc->blocks.gyro_M, mg}}) {
      b->mode = BlockMode::kPrior;
      b->nominal = m;
      b->prior_sigma = Eigen::VectorXd::Constant(m.size(), 0.005);
    }
    jc->blocks.accel_bias.mode = BlockMode::kPrior;
    jc->blocks.accel_bias.nominal = Eigen::Vector3d::Zero();
    jc->blocks.accel_bias.prior_sigma = Eigen::Vector3d::Constant(0.1);
  };
  const Case c = RunCase("single_axis_rotation", true, "fix", configure);
  const Result& r = c.out.result;
  EXPECT_EQ(r.extra["observability"]["motion"]["kind"].as<std::string>(), "single_axis_rotation");
  EXPECT_EQ(r.extra["observability"]["held"].size(), 0u) << "the priors determine what the motion cannot";
  EXPECT_GT(CheckWithinSigma(c), 45);
}

TEST(Degenerate, NoTranslationWarnsAndStillDeterminesEverythingFromRotation) {
  const Case c = RunCase("no_translation", false);
  const Result& r = c.out.result;
  EXPECT_EQ(r.extra["observability"]["motion"]["kind"].as<std::string>(), "no_translation");
  EXPECT_NE(r.extra["observability"]["motion"]["message"].as<std::string>().find("accelerometer"), std::string::npos);
  EXPECT_GT(CheckWithinSigma(c), 40);
}

TEST(Degenerate, AStaticRigHoldsWhatNeedsMotionAndReturnsTheRest) {
  const Case c = RunCase("static", true);
  const Result& r = c.out.result;
  EXPECT_EQ(r.extra["observability"]["motion"]["kind"].as<std::string>(), "static");
  const auto f = Flagged(r);
  EXPECT_TRUE(AnyFlagged(f, "T_tool_cam")) << "the hand-eye needs motion";
  EXPECT_TRUE(AnyFlagged(f, "T_cam_imu")) << "the IMU extrinsics need motion";
  EXPECT_TRUE(f.count("clock.offset")) << "the clock offset needs motion";
  EXPECT_TRUE(AnyFlagged(f, "imu.gyro.M")) << "the gyro's misalignment needs rotation";
  EXPECT_GT(CheckWithinSigma(c), 8);
}

TEST(Degenerate, HeldAsPriorsTheUndeterminedParametersGetThePriorsSigma) {
  const Case c = RunCase("static", true, "prior");
  const Result& r = c.out.result;
  ASSERT_GT(r.extra["observability"]["held"].size(), 5u);
  for (const auto& h : r.extra["observability"]["held"]) {
    const std::string name = h["name"].as<std::string>();
    EXPECT_NE(h["action"].as<std::string>().find("prior"), std::string::npos) << name;
    const auto* e = r.Find(name);
    // Rotation axes (held on the tangent, reported as rotation vectors) and gravity tilts (reported as a vector)
    // have no entry of their own to compare.
    const std::string comp = name.substr(name.rfind('.') + 1);
    if (!e || comp == "rx" || comp == "ry" || comp == "rz") continue;
    ASSERT_TRUE(e->sigma.has_value()) << name << " held by a prior has a sigma";
    // The posterior sigma of a held coordinate is at most the prior's (prior_scale 1 x the weak threshold),
    // and the data, which cannot determine it, make it hardly smaller.
    const double prior = h["prior_sigma"].as<double>();
    EXPECT_LE(*e->sigma, prior * 1.0001) << name;
    EXPECT_GT(*e->sigma, 0.5 * prior) << name;
  }
  EXPECT_GT(CheckWithinSigma(c), 8);
}

}  // namespace
}  // namespace rigcal
