// End to end on simulated data with ground truth (pose_only_sim.h): the solver, which never sees the truth,
// recovers T_tool_cam, T_base_target and clock.offset within 3 sigma, and over a small Monte Carlo (10 seeds)
// the RMS error is about the mean sigma (ratio within [0.6, 1.6]), per block and pooled.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "pose_only_sim.h"
#include "rigcal/solver/pose_only.h"

namespace rigcal {
namespace {

using testing_pose::MakeSimDataset;
using testing_pose::SimTruth;

// The truth's scalars in the result's names. Rotation errors are the left-perturbation phi
// (R_true = Exp(phi) R_est), whose covariance the result states.
std::map<std::string, double> Errors(const Result& r, const SimTruth& t) {
  std::map<std::string, double> e;
  auto pose = [&](const std::string& name, const Pose& truth) {
    Eigen::Vector3d rv(r.Find(name + ".rx")->value, r.Find(name + ".ry")->value, r.Find(name + ".rz")->value);
    const Eigen::Vector3d phi = RotationErrorLeft(truth.q, ExpQ(rv));
    const char* ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      e[name + ".t" + ax[k]] = r.Find(name + ".t" + ax[k])->value - truth.p[k];
      e[name + ".r" + ax[k]] = phi[k];
    }
  };
  if (t.eye_to_hand) {
    pose("T_base_cam", t.T_base_cam);
    pose("T_tool_target", t.T_tool_target);
  } else {
    pose("T_tool_cam", t.T_tool_cam);
    pose("T_base_target", t.T_base_target);
  }
  e["clock.offset"] = r.Find("clock.offset")->value - t.offset;
  return e;
}

PoseOnlyConfig QuietConfig() {
  PoseOnlyConfig c;
  c.quiet = true;
  return c;
}

TEST(PoseOnlySim, RecoversHandEyeTargetAndOffsetWithin3Sigma) {
  const SimTruth truth;
  const Dataset d = MakeSimDataset(truth, 1);
  const Result r = SolvePoseOnly(d, QuietConfig());
  EXPECT_EQ(r.method, "pose_only");
  for (const auto& [name, err] : Errors(r, truth)) {
    const Estimate* e = r.Find(name);
    ASSERT_TRUE(e && e->sigma) << name;
    EXPECT_GT(*e->sigma, 0.0) << name;
    EXPECT_LT(std::abs(err), 3 * *e->sigma) << name << " error " << err << " sigma " << *e->sigma;
  }
  // The a-posteriori noise is the simulated one (per axis, 900 poses: within 10 %).
  const auto& noise = r.extra["noise"];
  for (const char* ax : {"x", "y", "z"}) {
    EXPECT_NEAR(noise[std::string("rotation_rad_") + ax].as<double>(), truth.rot_sigma, 0.1 * truth.rot_sigma);
    EXPECT_NEAR(noise[std::string("position_m_") + ax].as<double>(), truth.pos_sigma, 0.1 * truth.pos_sigma);
  }
  EXPECT_EQ(r.Find("clock.drift")->status, "fixed");
  std::printf("sim: clock.offset %.4f ms (truth %.1f ms) sigma %.4f ms; T_tool_cam.tx err %.4f mm sigma %.4f mm\n",
              r.Find("clock.offset")->value * 1e3, truth.offset * 1e3, *r.Find("clock.offset")->sigma * 1e3,
              Errors(r, truth)["T_tool_cam.tx"] * 1e3, *r.Find("T_tool_cam.tx")->sigma * 1e3);
}

// Eye-to-hand streams (the camera fixed in the base, the target on the tool): T_base_cam, T_tool_target and the
// offset within 3 sigma, the eye-in-hand names absent, and over 10 seeds the NEES of the 13 scalars (hand-eye,
// target, offset) averages near 13.
TEST(PoseOnlySim, EyeToHandRecoversTheCameraInTheBaseTheTargetOnTheToolAndTheOffset) {
  SimTruth truth;
  truth.eye_to_hand = true;
  double nees_sum = 0;
  const int runs = 10;
  for (int seed = 0; seed < runs; ++seed) {
    const Dataset d = MakeSimDataset(truth, 200 + seed);
    const Result r = SolvePoseOnly(d, QuietConfig());
    ASSERT_EQ(r.extra["rig"].as<std::string>(), "eye_to_hand");
    EXPECT_EQ(r.Find("T_tool_cam.tx"), nullptr);
    const auto err = Errors(r, truth);
    Eigen::VectorXd e(13);
    std::vector<std::string> names;
    for (const auto& [name, v] : err) {
      const Estimate* est = r.Find(name);
      ASSERT_TRUE(est && est->sigma) << name;
      if (seed == 0) EXPECT_LT(std::abs(v), 3 * *est->sigma) << name << " error " << v << " sigma " << *est->sigma;
      e[static_cast<int>(names.size())] = v;
      names.push_back(name);
    }
    Eigen::MatrixXd P(13, 13);
    for (int a = 0; a < 13; ++a)
      for (int b = 0; b < 13; ++b) {
        const auto fa = std::find(r.covariance_names.begin(), r.covariance_names.end(), names[a]);
        const auto fb = std::find(r.covariance_names.begin(), r.covariance_names.end(), names[b]);
        ASSERT_TRUE(fa != r.covariance_names.end() && fb != r.covariance_names.end());
        P(a, b) = r.covariance(fa - r.covariance_names.begin(), fb - r.covariance_names.begin());
      }
    // Errors as estimate - truth for translations and the offset, truth-from-estimate for rotations: the sign of
    // a whole axis does not change the NEES, but a mix within a correlated pair does; use one convention.
    for (int a = 0; a < 13; ++a)
      if (names[a].find(".t") != std::string::npos || names[a] == "clock.offset") e[a] = -e[a];
    nees_sum += e.dot(P.ldlt().solve(e));
  }
  const double mean = nees_sum / runs;
  std::printf("eye_to_hand pose_only: mean NEES %.2f over %d seeds (13 dof; 99.9 %% interval of the mean ~[7.2, 20.6])\n",
              mean, runs);
  EXPECT_GT(mean, 7.2);
  EXPECT_LT(mean, 20.6);
}

TEST(PoseOnlySim, MonteCarloErrorsMatchSigmas) {
  const SimTruth truth;
  std::map<std::string, double> se, ss;  // block -> sum of squared errors / sum of sigmas
  std::map<std::string, int> n;
  double pooled_se = 0, pooled_ss = 0;
  int pooled_n = 0;
  const int kSeeds = 10;
  for (int seed = 0; seed < kSeeds; ++seed) {
    const Dataset d = MakeSimDataset(truth, 100 + seed);
    const Result r = SolvePoseOnly(d, QuietConfig());
    for (const auto& [name, err] : Errors(r, truth)) {
      const double sig = *r.Find(name)->sigma;
      // Blocks: T_tool_cam.t, T_tool_cam.r, T_base_target.t, T_base_target.r, clock.offset.
      const std::string block = name.rfind("clock.", 0) == 0 ? name : name.substr(0, name.size() - 1);
      se[block] += err * err;
      ss[block] += sig;
      ++n[block];
      pooled_se += (err / sig) * (err / sig);
      pooled_ss += 1;
      ++pooled_n;
    }
  }
  for (const auto& [block, s2] : se) {
    const double ratio = std::sqrt(s2 / n[block]) / (ss[block] / n[block]);
    std::printf("monte carlo (%d seeds): %-16s rms error / mean sigma = %.3f\n", kSeeds, block.c_str(), ratio);
    EXPECT_GT(ratio, 0.6) << block;
    EXPECT_LT(ratio, 1.6) << block;
  }
  const double pooled = std::sqrt(pooled_se / pooled_n);
  std::printf("monte carlo: rms of error/sigma over all %d scalars = %.3f\n", pooled_n, pooled);
  EXPECT_GT(pooled, 0.8);
  EXPECT_LT(pooled, 1.25);
}

TEST(PoseOnlySim, EstimatesDriftWhenSelected) {
  SimTruth truth;
  Dataset d = MakeSimDataset(truth, 2);
  // A drift of 1e-4: t_robot = t_pc + offset + drift * t_pc (t_pc from the first camera pose); re-stamp the
  // camera poses so the same physical instants carry drifted PC stamps.
  const double drift = 1e-4;
  const int64_t pc0 = d.target_poses.front().stamp_ns;
  for (auto& o : d.target_poses) {
    const double t = (o.stamp_ns - pc0) * 1e-9;  // t_robot - offset for the undrifted clock
    o.stamp_ns = pc0 + static_cast<int64_t>(std::llround(t / (1.0 + drift) * 1e9));
  }
  PoseOnlyConfig c = QuietConfig();
  c.estimate_drift = true;
  const Result r = SolvePoseOnly(d, c);
  const Estimate* e = r.Find("clock.drift");
  ASSERT_TRUE(e && e->sigma);
  EXPECT_EQ(e->status, "estimated");
  EXPECT_LT(std::abs(e->value - drift), 3 * *e->sigma) << e->value << " +- " << *e->sigma;
  EXPECT_LT(std::abs(r.Find("clock.offset")->value - truth.offset), 3 * *r.Find("clock.offset")->sigma);
}

// covariance.method block_jackknife on white noise: the delete-a-block spread (2 s blocks, 15 blocks) equals the
// white (J^T J)^-1 sigma up to the jackknife's sampling scatter (~1/sqrt(2 (n-1)) = 19 %): every ratio within
// [0.5, 1.6], their RMS within [0.75, 1.3]; the estimates are the same solve's.
TEST(PoseOnlySim, BlockJackknifeSigmasMatchWhiteSigmasOnWhiteNoise) {
  const SimTruth truth;
  const Dataset d = MakeSimDataset(truth, 3);
  PoseOnlyConfig c = QuietConfig();
  const Result white = SolvePoseOnly(d, c);
  c.covariance = rigcal::PoseCovariance::kBlockJackknife;
  c.jackknife_block_s = 2.0;
  const Result jack = SolvePoseOnly(d, c);
  ASSERT_EQ(jack.extra["noise"]["covariance_method"].as<std::string>(), "block_jackknife");
  EXPECT_EQ(jack.extra["noise"]["block_jackknife_blocks"].as<int>(), 15);
  double ss = 0;
  int n = 0;
  for (const auto& [name, err] : Errors(jack, truth)) {
    const Estimate *j = jack.Find(name), *w = white.Find(name);
    ASSERT_TRUE(j && j->sigma && w && w->sigma) << name;
    EXPECT_DOUBLE_EQ(j->value, w->value) << name;
    const double ratio = *j->sigma / *w->sigma;
    std::printf("jackknife/white sigma %-18s %.3f\n", name.c_str(), ratio);
    EXPECT_GT(ratio, 0.5) << name;
    EXPECT_LT(ratio, 1.6) << name;
    ss += ratio * ratio;
    ++n;
  }
  const double rms = std::sqrt(ss / n);
  std::printf("jackknife/white sigma RMS over %d: %.3f\n", n, rms);
  EXPECT_GT(rms, 0.75);
  EXPECT_LT(rms, 1.3);
}

}  // namespace
}  // namespace rigcal
