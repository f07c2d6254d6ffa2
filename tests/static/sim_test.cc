// Simulated static datasets (known intrinsics, poses, hand-eye) recovered within their sigmas, and the
// configuration reader's strictness.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "rigcal/core/error.h"
#include "rigcal/import/import.h"
#include "rigcal/models/camera.h"
#include "rigcal/solver/camera_rig.h"
#include "static_test_util.h"

namespace {

using rigcal::Dataset;
using rigcal::Pose;
using rigcal_test::Get;
using rigcal_test::Sigma;

const double kTruth[9] = {800.0, 805.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4, 0.0};

// A 10x8 board (40 mm) seen from n poses at 0.6..1.0 m with tilts up to `tilt` rad (default ~0.5; 0: every view
// parallel to the image plane, turned about the optical axis only); corners outside the 1280x960 image dropped;
// Gaussian pixel noise sigma_px (seeded).
Dataset MakeStatic(int n, double sigma_px, unsigned seed, std::vector<Pose>* T_cam_target, double tilt = 0.5) {
  rigcal_test::BoardViews o;
  o.n = n;
  o.sigma_px = sigma_px;
  o.seed = seed;
  o.tilt = tilt;
  return rigcal_test::SimulateBoardViews(kTruth, o, T_cam_target);
}

rigcal::StaticConfig Config(rigcal::StaticKind kind) {
  rigcal::StaticConfig c;
  c.kind = kind;
  c.fixed_intrinsics = {"k3"};
  c.select_lens = false;  // the simulated camera's k3 is 0 and held (the selection has its own tests)
  c.quiet = true;
  return c;
}

TEST(CameraOnly, RecoversSimulatedIntrinsicsWithinTheirSigmas) {
  const Dataset d = MakeStatic(20, 0.3, 11, nullptr);
  const rigcal::Result r = rigcal::SolveStatic(d, Config(rigcal::StaticKind::kCameraOnly));
  EXPECT_EQ(r.method, "camera_only");
  for (int k = 0; k < 8; ++k) {
    const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
    const double err = Get(r, n).value - kTruth[k];
    ASSERT_GT(Sigma(r, n), 0.0) << n;
    std::printf("%-10s error %+.3e  sigma %.3e  (%.2f sigma)\n", n.c_str(), err, Sigma(r, n), err / Sigma(r, n));
    EXPECT_LT(std::abs(err), 4.0 * Sigma(r, n)) << n;
  }
  EXPECT_EQ(Get(r, "camera.k3").status, "fixed");
  EXPECT_EQ(Get(r, "camera.k3").value, 0.0);
  // The a-posteriori pixel noise is the simulated one (2N ~ 3000 residuals: ~1.3 % standard error).
  const double sigma_hat = r.extra["noise"]["corner_px"].as<double>();
  EXPECT_NEAR(sigma_hat, 0.3, 0.03);
  EXPECT_NEAR(r.residuals.at("camera").rms, 0.3, 0.03);
}

// A board bent by 1.5 mm along x and -1 mm along y (mrcal's calobject_warp, the size measured on EuRoC's
// AprilGrid): with target_warp: estimate the warp and every intrinsic come back within 4 sigma and the residuals are
// the simulated noise; taken as flat, the same corners leave a systematic residual and a worse fit.
TEST(CameraOnly, RecoversASimulatedBoardWarpWithinItsSigmas) {
  rigcal_test::BoardViews o;
  o.n = 30;
  o.sigma_px = 0.2;
  o.seed = 21;
  o.warp[0] = 0.0015;
  o.warp[1] = -0.001;
  const Dataset d = rigcal_test::SimulateBoardViews(kTruth, o);
  rigcal::StaticConfig c = Config(rigcal::StaticKind::kCameraOnly);
  c.estimate_warp = true;
  const rigcal::Result r = rigcal::SolveStatic(d, c);
  for (int k = 0; k < 2; ++k) {
    const std::string n = k == 0 ? "target.warp_x" : "target.warp_y";
    const double err = Get(r, n).value - o.warp[k];
    ASSERT_GT(Sigma(r, n), 0.0) << n;
    std::printf("%-14s %.6f m  error %+.3e  sigma %.3e  (%.2f sigma)\n", n.c_str(), Get(r, n).value, err,
                Sigma(r, n), err / Sigma(r, n));
    EXPECT_LT(std::abs(err), 4.0 * Sigma(r, n)) << n;
    EXPECT_LT(Sigma(r, n), 2e-4) << n;  // a warp of 1 mm is well determined by 30 views
  }
  EXPECT_EQ(Get(r, "target.warp_x").unit, "m");
  for (int k = 0; k < 8; ++k) {
    const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
    const double err = Get(r, n).value - kTruth[k];
    EXPECT_LT(std::abs(err), 4.0 * Sigma(r, n)) << n << " error " << err << " sigma " << Sigma(r, n);
  }
  EXPECT_NEAR(r.residuals.at("camera").rms, 0.2, 0.02);
  ASSERT_TRUE(r.extra["projection_uncertainty"]);
  c.estimate_warp = false;
  const rigcal::Result flat = rigcal::SolveStatic(d, c);
  std::printf("RMS warped %.4f px, flat %.4f px\n", r.residuals.at("camera").rms, flat.residuals.at("camera").rms);
  EXPECT_GT(flat.residuals.at("camera").rms, 1.2 * r.residuals.at("camera").rms);
  EXPECT_EQ(flat.Find("target.warp_x"), nullptr);
}

// target_warp: auto picks the warped model on the warped board and the flat one on the flat board (the same views
// and noise), and says so in result.yaml warp_selection:.
TEST(CameraOnly, WarpSelectionChoosesTheWarpOnlyWhereTheBoardIsBent) {
  for (bool bent : {true, false}) {
    SCOPED_TRACE(bent ? "bent" : "flat");
    rigcal_test::BoardViews o;
    o.n = 30;
    o.sigma_px = 0.2;
    o.seed = 22;
    if (bent) {
      o.warp[0] = 0.0015;
      o.warp[1] = -0.001;
    }
    const Dataset d = rigcal_test::SimulateBoardViews(kTruth, o);
    rigcal::StaticConfig c = Config(rigcal::StaticKind::kCameraOnly);
    c.estimate_warp = c.select_warp = true;
    const rigcal::Result r = rigcal::SolveStatic(d, c);
    const YAML::Node ws = r.extra["warp_selection"];
    ASSERT_TRUE(ws) << "no warp_selection";
    const double diff = ws["bic_flat_minus_warped"].as<double>();
    std::printf("%s board: %s, BIC flat - warped %.1f\n", bent ? "bent" : "flat", ws["chosen"].as<std::string>().c_str(),
                diff);
    EXPECT_EQ(diff > 0, bent);
    EXPECT_EQ(r.Find("target.warp_x") != nullptr, bent);
    EXPECT_NEAR(ws["flat"]["bic"].as<double>() - ws["warped"]["bic"].as<double>(), diff, 1e-6);
    for (int k = 0; k < 8; ++k) {
      const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
      EXPECT_LT(std::abs(Get(r, n).value - kTruth[k]), 4.0 * Sigma(r, n)) << n;
    }
  }
}

// Views all parallel to the image plane cannot separate the focal length from the board's distance (f and every
// z scale together, k1 .. p2 with them): the solve reports fx and fy unobservable (no sigma) instead of stopping.
// cx, cy trade against the boards' x, y positions except through the distortion, so they are estimated, weakly
// (sigma ~5 px here against ~1 px with tilted views), and within 4 of those sigmas.
TEST(CameraOnly, ParallelViewsReportTheFocalLengthUnobservableInsteadOfThrowing) {
  const Dataset d = MakeStatic(12, 0.3, 7, nullptr, 0.0);
  rigcal::StaticConfig c = Config(rigcal::StaticKind::kCameraOnly);
  Eigen::VectorXd nominal(9);
  // Zhang's method cannot start from parallel views; a nominal value within 0.5 % (a datasheet's) does.
  nominal << 796.0, 801.0, 645.0, 476.0, -0.18, 0.04, 0.0, 0.0, 0.0;
  c.nominal_intrinsics = nominal;
  c.projection_uncertainty.reset();
  rigcal::Result r;
  ASSERT_NO_THROW(r = rigcal::SolveStatic(d, c));
  for (const char* n : {"camera.fx", "camera.fy"}) {
    EXPECT_EQ(Get(r, n).status, "unobservable") << n;
    EXPECT_FALSE(Get(r, n).sigma.has_value()) << n;
  }
  const YAML::Node unobs = r.extra["observability"]["unobservable"];
  ASSERT_TRUE(unobs.IsSequence());
  std::vector<std::string> names;
  for (const auto& u : unobs) names.push_back(u.as<std::string>());
  EXPECT_NE(std::find(names.begin(), names.end(), "camera.fx"), names.end());
  for (int k : {2, 3}) {
    const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
    ASSERT_EQ(Get(r, n).status, "estimated") << n;
    const double err = Get(r, n).value - kTruth[k];
    std::printf("%-10s error %+.3e  sigma %.3e\n", n.c_str(), err, Sigma(r, n));
    EXPECT_LT(std::abs(err), 4.0 * Sigma(r, n)) << n;
  }
}

TEST(CameraOnly, ConfiguredNoiseScalesSigmaAndEstimatedNoiseDoesNot) {
  const Dataset d = MakeStatic(12, 0.3, 5, nullptr);
  rigcal::StaticConfig c = Config(rigcal::StaticKind::kCameraOnly);
  c.estimate_noise = false;
  c.corner_px = 0.6;
  const rigcal::Result a = rigcal::SolveStatic(d, c);
  c.corner_px = 1.2;
  const rigcal::Result b = rigcal::SolveStatic(d, c);
  c.estimate_noise = true;
  const rigcal::Result e = rigcal::SolveStatic(d, c);
  EXPECT_NEAR(Sigma(b, "camera.fx") / Sigma(a, "camera.fx"), 2.0, 1e-6);
  EXPECT_NEAR(Get(a, "camera.fx").value, Get(b, "camera.fx").value, 1e-6);
  const double ratio = Sigma(e, "camera.fx") / Sigma(a, "camera.fx");
  EXPECT_NEAR(ratio, e.extra["noise"]["corner_px"].as<double>() / 0.6, 1e-6);
}

TEST(HandEye, RecoversSimulatedStationsWithinTheirSigmas) {
  std::vector<Pose> T_ct;
  Dataset d = MakeStatic(10, 0.3, 23, &T_ct);
  const Pose T_tool_cam = Pose::FromRotVec(Eigen::Vector3d(0.01, 0.02, 1.57), Eigen::Vector3d(0.05, -0.03, 0.04));
  const Pose T_base_target = Pose::FromRotVec(Eigen::Vector3d(3.0, 0.1, 0.05), Eigen::Vector3d(0.5, 0.1, 0.02));
  for (size_t i = 0; i < T_ct.size(); ++i) {
    rigcal::RobotPose rp;
    rp.stamp_ns = d.images[i].stamp_ns;
    rp.T_base_tool = T_base_target * T_ct[i].Inverse() * T_tool_cam.Inverse();
    d.robot.push_back(rp);
  }
  d.robot_discrete = true;
  for (bool fixed : {true, false}) {
    rigcal::StaticConfig c = Config(rigcal::StaticKind::kHandEye);
    c.estimate_intrinsics = !fixed;
    if (fixed) c.nominal_intrinsics = Eigen::Map<const Eigen::VectorXd>(kTruth, 9);
    const rigcal::Result r = rigcal::SolveStatic(d, c);
    EXPECT_EQ(r.method, "hand_eye");
    for (const auto& [pre, T] : {std::pair<std::string, Pose>{"T_tool_cam", T_tool_cam}, {"T_base_target", T_base_target}}) {
      const Pose E = rigcal_test::PoseOf(r, pre);
      const Eigen::Vector3d dt = E.p - T.p;
      const Eigen::Vector3d dr = rigcal::RotationErrorLeft(T.q, E.q);
      for (int k = 0; k < 3; ++k) {
        const std::string tn = pre + ".t" + "xyz"[k], rn = pre + ".r" + "xyz"[k];
        std::printf("%s intrinsics %s: %s error %+.2e (sigma %.2e), %s error %+.2e (sigma %.2e)\n", pre.c_str(),
                    fixed ? "fixed" : "estimated", tn.c_str(), dt[k], Sigma(r, tn), rn.c_str(), dr[k], Sigma(r, rn));
        EXPECT_LT(std::abs(dt[k]), 4 * Sigma(r, tn)) << tn;
        EXPECT_LT(std::abs(dr[k]), 4 * Sigma(r, rn)) << rn;
      }
    }
    EXPECT_EQ(Get(r, "camera.fx").status, fixed ? "fixed" : "estimated");
  }
}

// robot_poses: estimated on stations whose measured T_base_tool carries Gaussian noise (2 mm per axis, 0.2 deg
// per axis, left perturbation): over 8 seeds the variance components recover both robot noise figures and the
// pixel noise, and the hand-eye errors normalised by their sigmas have an RMS near 1 (the covariance is right).
TEST(HandEye, EstimatedRobotPosesRecoverTheRobotNoiseAndConsistentSigmas) {
  const Pose T_tool_cam = Pose::FromRotVec(Eigen::Vector3d(0.01, 0.02, 1.57), Eigen::Vector3d(0.05, -0.03, 0.04));
  const Pose T_base_target = Pose::FromRotVec(Eigen::Vector3d(3.0, 0.1, 0.05), Eigen::Vector3d(0.5, 0.1, 0.02));
  const double sp = 2e-3, sr = 0.2 * M_PI / 180;
  double ss = 0;
  int n = 0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::vector<Pose> T_ct;
    Dataset d = MakeStatic(20, 0.3, 100 + seed, &T_ct);
    std::mt19937 rng(seed);
    std::normal_distribution<double> N(0.0, 1.0);
    for (size_t i = 0; i < T_ct.size(); ++i) {
      rigcal::RobotPose rp;
      rp.stamp_ns = d.images[i].stamp_ns;
      const Pose T = T_base_target * T_ct[i].Inverse() * T_tool_cam.Inverse();
      const Eigen::Vector3d dr(sr * N(rng), sr * N(rng), sr * N(rng)), dp(sp * N(rng), sp * N(rng), sp * N(rng));
      rp.T_base_tool = Pose(rigcal::ExpQ(dr) * T.q, T.p + dp);
      d.robot.push_back(rp);
    }
    d.robot_discrete = true;
    rigcal::StaticConfig c = Config(rigcal::StaticKind::kHandEye);
    c.estimate_intrinsics = false;
    c.nominal_intrinsics = Eigen::Map<const Eigen::VectorXd>(kTruth, 9);
    c.robot_poses_estimated = true;
    c.robot_rotation_rad = 1e-3;
    c.robot_position_m = 1e-3;
    const rigcal::Result r = rigcal::SolveStatic(d, c);
    const double est_p = r.extra["noise"]["robot"]["position_m"].as<double>();
    const double est_r = r.extra["noise"]["robot"]["rotation_rad"].as<double>();
    const double est_px = r.extra["noise"]["corner_px"].as<double>();
    std::printf("seed %u: robot noise %.3f mm %.4f deg (simulated 2 mm 0.2 deg), pixels %.4f px (0.3)\n", seed,
                1e3 * est_p, est_r * 180 / M_PI, est_px);
    EXPECT_NEAR(est_p / sp, 1.0, 0.4);
    EXPECT_NEAR(est_r / sr, 1.0, 0.4);
    EXPECT_NEAR(est_px / 0.3, 1.0, 0.1);
    for (const auto& [pre, T] : {std::pair<std::string, Pose>{"T_tool_cam", T_tool_cam}, {"T_base_target", T_base_target}}) {
      const Pose E = rigcal_test::PoseOf(r, pre);
      const Eigen::Vector3d dt = E.p - T.p, dr = rigcal::RotationErrorLeft(T.q, E.q);
      for (int k = 0; k < 3; ++k) {
        const double zt = dt[k] / Sigma(r, pre + ".t" + "xyz"[k]), zr = dr[k] / Sigma(r, pre + ".r" + "xyz"[k]);
        EXPECT_LT(std::abs(zt), 4.5);
        EXPECT_LT(std::abs(zr), 4.5);
        ss += zt * zt + zr * zr;
        n += 2;
      }
    }
  }
  const double rms_z = std::sqrt(ss / n);
  std::printf("RMS of error / sigma over %d scalars: %.3f\n", n, rms_z);
  EXPECT_GT(rms_z, 0.7);
  EXPECT_LT(rms_z, 1.4);
}

TEST(HandEye, RejectsContinuousRobotRecordings) {
  Dataset d = MakeStatic(5, 0.3, 3, nullptr);
  for (const auto& im : d.images) d.robot.push_back({im.stamp_ns, Pose()});
  d.robot_discrete = false;
  EXPECT_THROW(rigcal::SolveStatic(d, Config(rigcal::StaticKind::kHandEye)), rigcal::InputError);
}

TEST(StaticConfig, IsStrictAndRecognisedByItsFormat) {
  const std::string dir = rigcal_test::FreshDir("config");
  std::filesystem::create_directories(dir);
  const std::string good = rigcal_test::WriteText(dir + "/good.yaml", "format: rigcal-camera-only-1\nfixed_intrinsics: [k3]\n");
  const std::string typo = rigcal_test::WriteText(dir + "/typo.yaml", "format: rigcal-camera-only-1\nfixed_intrinsic: [k3]\n");
  const std::string joint = rigcal_test::WriteText(dir + "/joint.yaml", "format: rigcal-joint-1\n");
  const std::string fixed_no_nominal = rigcal_test::WriteText(dir + "/he.yaml", "format: rigcal-hand-eye-1\nintrinsics: fixed\n");
  EXPECT_TRUE(rigcal::IsStaticProblemConfig(good));
  EXPECT_TRUE(rigcal::IsStaticProblemConfig(typo));
  EXPECT_FALSE(rigcal::IsStaticProblemConfig(joint));
  EXPECT_FALSE(rigcal::IsStaticProblemConfig(dir + "/missing.yaml"));
  EXPECT_NO_THROW(rigcal::LoadStaticConfig(good));
  EXPECT_THROW(rigcal::LoadStaticConfig(typo), rigcal::InputError);
  EXPECT_THROW(rigcal::LoadStaticConfig(fixed_no_nominal), rigcal::InputError);
  // The shipped configurations read.
  EXPECT_NO_THROW(rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only.yaml"));
  EXPECT_NO_THROW(rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/hand_eye.yaml"));
  // covariance: the time-correlation check, on by default (and in the shipped files), its block length in s.
  const rigcal::StaticConfig def = rigcal::LoadStaticConfig(good);
  EXPECT_TRUE(def.time_correlation.enabled);
  EXPECT_DOUBLE_EQ(def.time_correlation.block_s, 1.0);
  const rigcal::StaticConfig shipped =
      rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only.yaml");
  EXPECT_TRUE(shipped.time_correlation.enabled);
  EXPECT_EQ(shipped.time_correlation.lags, 4);
  EXPECT_EQ(def.time_correlation.lags, 0);  // without the key: each block on its own
  EXPECT_TRUE(shipped.outliers.per_image);
  const rigcal::StaticConfig off = rigcal::LoadStaticConfig(rigcal_test::WriteText(
      dir + "/off.yaml",
      "format: rigcal-camera-only-1\n"
      "covariance: {time_correlation: false, correlation_block: 5, correlation_lags: 2}\n"));
  EXPECT_FALSE(off.time_correlation.enabled);
  EXPECT_DOUBLE_EQ(off.time_correlation.block_s, 5.0);
  EXPECT_EQ(off.time_correlation.lags, 2);
  for (const char* bad : {"covariance: {correlation_block: 0}", "covariance: {correlation_block: .nan}",
                          "covariance: {correlation_lags: -1}", "covariance: {correlation_lags: 1001}",
                          "covariance: {correlation_lag: 4}"}) {
    try {
      rigcal::LoadStaticConfig(
          rigcal_test::WriteText(dir + "/bad.yaml", std::string("format: rigcal-camera-only-1\n") + bad + "\n"));
      ADD_FAILURE() << bad << ": no error";
    } catch (const rigcal::InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("line 2"), std::string::npos) << m;
      const std::string b = bad, key = b.substr(b.find('{') + 1, b.find(':', b.find('{')) - b.find('{') - 1);
      EXPECT_NE(m.find("covariance." + key), std::string::npos) << m;
    }
  }
}

// target_warp: auto | estimate | none (camera_only, hand_eye); a target it cannot bend is an InputError naming the key
// with estimate, and taken as given (flat, with the reason) with auto.
TEST(StaticConfig, TargetWarpKeyIsStrictAndNeedsAPlanarTarget) {
  const std::string dir = rigcal_test::FreshDir("static_cfg_warp");
  std::filesystem::create_directories(dir);
  const auto load = [&](const std::string& text) {
    return rigcal::LoadStaticConfig(rigcal_test::WriteText(dir + "/w.yaml", text));
  };
  EXPECT_FALSE(load("format: rigcal-camera-only-1\n").estimate_warp);
  EXPECT_TRUE(load("format: rigcal-camera-only-1\ntarget_warp: estimate\n").estimate_warp);
  EXPECT_FALSE(load("format: rigcal-camera-only-1\ntarget_warp: none\n").estimate_warp);
  const rigcal::StaticConfig a = load("format: rigcal-camera-only-1\ntarget_warp: auto\n");
  EXPECT_TRUE(a.estimate_warp && a.select_warp);
  const rigcal::StaticConfig shipped =
      rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only.yaml");
  EXPECT_TRUE(shipped.estimate_warp && shipped.select_warp);
  EXPECT_TRUE(load("format: rigcal-hand-eye-1\ntarget_warp: estimate\n").estimate_warp);
  const rigcal::StaticConfig he = rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/hand_eye.yaml");
  EXPECT_TRUE(he.estimate_warp && he.select_warp);
  for (const char* bad : {"format: rigcal-camera-only-1\ntarget_warp: yes\n",
                          "format: rigcal-hand-eye-1\ntarget_warp: [estimate]\n"}) {
    try {
      load(bad);
      ADD_FAILURE() << bad << ": no error";
    } catch (const rigcal::InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("line 2, key target_warp"), std::string::npos) << m;
    }
  }
  rigcal::StaticConfig c = Config(rigcal::StaticKind::kCameraOnly);
  c.estimate_warp = true;
  c.file = "w.yaml";
  Dataset d = MakeStatic(6, 0.3, 3, nullptr);
  d.target.points[5].z() = 0.002;  // not planar
  try {
    rigcal::SolveStatic(d, c);
    ADD_FAILURE() << "a non-planar target bent";
  } catch (const rigcal::InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("w.yaml"), std::string::npos) << m;
    EXPECT_NE(m.find("target_warp"), std::string::npos) << m;
    EXPECT_NE(m.find("planar"), std::string::npos) << m;
  }
  // auto (the shipped default) on the same target: solved as given, and result.yaml says why there is no warp.
  // A non-planar target needs a start for the intrinsics (Zhang's method takes planar ones only): without one,
  // bad input naming the key to give, not OpenCV's failure.
  c.select_warp = true;
  try {
    rigcal::SolveStatic(d, c);
    ADD_FAILURE() << "Zhang's method on a non-planar target";
  } catch (const rigcal::InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("w.yaml"), std::string::npos) << m;
    EXPECT_NE(m.find("nominal.camera.intrinsics"), std::string::npos) << m;
    EXPECT_NE(m.find("target point id 5 has z = 0.002 m"), std::string::npos) << m;
  }
  c.nominal_intrinsics = Eigen::Map<const Eigen::VectorXd>(kTruth, 9);
  const rigcal::Result r = rigcal::SolveStatic(d, c);
  EXPECT_EQ(r.Find("target.warp_x"), nullptr);
  ASSERT_TRUE(r.extra["warp_selection"]);
  EXPECT_EQ(r.extra["warp_selection"]["chosen"].as<std::string>(), "flat");
  EXPECT_NE(r.extra["warp_selection"]["reason"].as<std::string>().find("planar"), std::string::npos);
}

// target_points: auto | estimate | none (camera_only only); estimate on a target whose points cannot be refined (not
// planar, or seen too few times) is an InputError naming the key; auto there keeps the points and says why.
TEST(StaticConfig, TargetPointsKeyIsStrictAndNeedsAPlanarWellSeenTarget) {
  const std::string dir = rigcal_test::FreshDir("static_cfg_points");
  std::filesystem::create_directories(dir);
  const auto load = [&](const std::string& text) {
    return rigcal::LoadStaticConfig(rigcal_test::WriteText(dir + "/p.yaml", text));
  };
  EXPECT_FALSE(load("format: rigcal-camera-only-1\n").estimate_points);
  const rigcal::StaticConfig e = load("format: rigcal-camera-only-1\ntarget_points: estimate\n");
  EXPECT_TRUE(e.estimate_points && !e.select_points);
  EXPECT_FALSE(load("format: rigcal-camera-only-1\ntarget_points: none\n").estimate_points);
  const rigcal::StaticConfig a = load("format: rigcal-camera-only-1\ntarget_points: auto\n");
  EXPECT_TRUE(a.estimate_points && a.select_points);
  const rigcal::StaticConfig shipped =
      rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only.yaml");
  EXPECT_TRUE(shipped.estimate_points && shipped.select_points);
  const rigcal::StaticConfig bouguet =
      rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only_bouguet.yaml");
  EXPECT_FALSE(bouguet.estimate_points);  // the toolbox's model: the points as given
  for (const char* bad : {"format: rigcal-camera-only-1\ntarget_points: yes\n",
                          "format: rigcal-hand-eye-1\ntarget_points: estimate\n"}) {
    try {
      load(bad);
      ADD_FAILURE() << bad << ": no error";
    } catch (const rigcal::InputError& ex) {
      const std::string m = ex.what();
      EXPECT_NE(m.find("p.yaml"), std::string::npos) << m;
      EXPECT_NE(m.find("line 2, key target_points"), std::string::npos) << m;
    }
  }
  rigcal::StaticConfig c = Config(rigcal::StaticKind::kCameraOnly);
  c.estimate_points = true;
  c.file = "p.yaml";
  const auto expect_refusal = [&](const Dataset& d, const char* why) {
    try {
      rigcal::SolveStaticCameras(d, c);
      ADD_FAILURE() << "refined: " << why;
    } catch (const rigcal::InputError& ex) {
      const std::string m = ex.what();
      EXPECT_NE(m.find("p.yaml"), std::string::npos) << m;
      EXPECT_NE(m.find("key target_points"), std::string::npos) << m;
      EXPECT_NE(m.find(why), std::string::npos) << m;
    }
  };
  // Six views: every point seen at most 6 times, below the 40 a refined point needs.
  const Dataset few = MakeStatic(6, 0.3, 3, nullptr);
  expect_refusal(few, "seen 40 times or more");
  Dataset bent = MakeStatic(6, 0.3, 3, nullptr);
  bent.target.points[5].z() = 0.002;  // not planar
  c.nominal_intrinsics = Eigen::Map<const Eigen::VectorXd>(kTruth, 9);
  expect_refusal(bent, "planar");
  // auto (the shipped default): the points as given, the one camera's own result, and why.
  c.select_points = true;
  const rigcal::Result r = rigcal::SolveStaticCameras(few, c);
  ASSERT_TRUE(r.extra["target_refinement"]);
  EXPECT_EQ(r.extra["target_refinement"]["chosen"].as<std::string>(), "nominal");
  EXPECT_NE(r.extra["target_refinement"]["reason"].as<std::string>().find("seen 40 times"), std::string::npos);
  EXPECT_TRUE(r.extra["images"]);  // the one-camera solve's own layout
  EXPECT_EQ(r.files.count("target_points_refined.csv"), 0u);
}

TEST(Import, GlobMatchesStarAndQuestionMark) {
  EXPECT_TRUE(rigcal::GlobMatch("left??.jpg", "left01.jpg"));
  EXPECT_FALSE(rigcal::GlobMatch("left??.jpg", "left.jpg"));
  EXPECT_TRUE(rigcal::GlobMatch("*.png", "franka_image-1.png"));
  EXPECT_FALSE(rigcal::GlobMatch("*.png", "franka_pose_rPe_1.yaml"));
}

}  // namespace

namespace {

// Eye-to-hand stations (dataset rig: eye_to_hand): the camera fixed in the base, the board on the tool,
// T_base_tool_i = T_base_cam T_cam_target_i T_tool_target^-1; 20 stations, 0.3 px. Robot poses exact, and
// measured with noise (2 mm, 0.2 deg per axis) and estimated: every entry of T_base_cam and T_tool_target within
// 4.5 sigma of the truth, and the NEES of the 12 within its 99.9 % bound (chi2 12 dof: 32.9).
TEST(HandEye, EyeToHandStationsRecoverTheCameraInTheBaseAndTheTargetOnTheTool) {
  const Pose T_base_cam = Pose::FromRotVec(Eigen::Vector3d(2.2, 0.3, -0.2), Eigen::Vector3d(0.9, -0.4, 1.1));
  const Pose T_tool_target = Pose::FromRotVec(Eigen::Vector3d(0.05, -0.1, 0.7), Eigen::Vector3d(0.02, 0.03, 0.09));
  const double sp = 2e-3, sr = 0.2 * M_PI / 180;
  for (bool estimated : {false, true}) {
    std::vector<Pose> T_ct;
    Dataset d = MakeStatic(20, 0.3, estimated ? 41 : 40, &T_ct);
    d.rig = "eye_to_hand";
    std::mt19937 rng(9);
    std::normal_distribution<double> N(0.0, 1.0);
    for (size_t i = 0; i < T_ct.size(); ++i) {
      rigcal::RobotPose rp;
      rp.stamp_ns = d.images[i].stamp_ns;
      const Pose T = T_base_cam * T_ct[i] * T_tool_target.Inverse();
      const Eigen::Vector3d dr(sr * N(rng), sr * N(rng), sr * N(rng)), dp(sp * N(rng), sp * N(rng), sp * N(rng));
      rp.T_base_tool = estimated ? Pose(rigcal::ExpQ(dr) * T.q, T.p + dp) : T;
      d.robot.push_back(rp);
    }
    d.robot_discrete = true;
    rigcal::StaticConfig c = Config(rigcal::StaticKind::kHandEye);
    c.estimate_intrinsics = false;
    c.nominal_intrinsics = Eigen::Map<const Eigen::VectorXd>(kTruth, 9);
    c.robot_poses_estimated = estimated;
    c.robot_rotation_rad = 1e-3;
    c.robot_position_m = 1e-3;
    const rigcal::Result r = rigcal::SolveStatic(d, c);
    EXPECT_EQ(r.extra["rig"].as<std::string>(), "eye_to_hand");
    EXPECT_EQ(r.Find("T_tool_cam.tx"), nullptr);
    std::vector<std::string> names;
    Eigen::VectorXd err(12);
    int k = 0;
    for (const auto& [pre, T] :
         {std::pair<std::string, Pose>{"T_base_cam", T_base_cam}, {"T_tool_target", T_tool_target}}) {
      const Pose E = rigcal_test::PoseOf(r, pre);
      // Both as truth - estimate (RotationErrorLeft = Log(R_true R_est^T)), as the NEES needs.
      const Eigen::Vector3d dt = T.p - E.p, dr = rigcal::RotationErrorLeft(T.q, E.q);
      for (int a = 0; a < 3; ++a) {
        const std::string tn = pre + ".t" + "xyz"[a], rn = pre + ".r" + "xyz"[a];
        std::printf("robot poses %s: %s %+.2e (%.2f sigma), %s %+.2e (%.2f sigma)\n",
                    estimated ? "estimated" : "exact", tn.c_str(), dt[a], dt[a] / Sigma(r, tn), rn.c_str(), dr[a],
                    dr[a] / Sigma(r, rn));
        EXPECT_LT(std::abs(dt[a]), 4.5 * Sigma(r, tn)) << tn;
        EXPECT_LT(std::abs(dr[a]), 4.5 * Sigma(r, rn)) << rn;
      }
      for (int a = 0; a < 3; ++a, ++k) {
        err[k] = dt[a];
        names.push_back(pre + ".t" + "xyz"[a]);
      }
      for (int a = 0; a < 3; ++a, ++k) {
        err[k] = dr[a];
        names.push_back(pre + ".r" + "xyz"[a]);
      }
    }
    // NEES with the joint covariance of the 12 entries (result covariance, by name).
    Eigen::MatrixXd P(12, 12);
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 12; ++j) {
        const auto fi = std::find(r.covariance_names.begin(), r.covariance_names.end(), names[i]);
        const auto fj = std::find(r.covariance_names.begin(), r.covariance_names.end(), names[j]);
        ASSERT_TRUE(fi != r.covariance_names.end() && fj != r.covariance_names.end()) << names[i] << " " << names[j];
        P(i, j) = r.covariance(fi - r.covariance_names.begin(), fj - r.covariance_names.begin());
      }
    const double nees = err.dot(P.ldlt().solve(err));
    std::printf("robot poses %s: NEES %.2f (12 dof, 99.9 %% bound 32.9)\n", estimated ? "estimated" : "exact", nees);
    EXPECT_LT(nees, 32.9);
  }
}

}  // namespace
