// `rigcal simulate` of robot stations (configs/sim/stations_*.yaml, sim/stations.h), eye-to-hand and eye-in-hand,
// then `rigcal solve` without --config (the dataset's stations and images choose hand_eye, its shipped
// configuration: robot poses estimated, intrinsics estimated, lens selection, outlier rounds), checked against
// ground_truth.yaml: every estimated entry within 4.5 sigma and the NEES of all of them within its 99.9 % bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>

#include "rigcal/core/lie.h"
#include "rigcal/models/camera.h"
#include "rigcal/io/result.h"
#include "static_test_util.h"

namespace {

namespace fs = std::filesystem;

// chi-square 99.9 % quantiles for the dimensions these solves have (scipy.stats.chi2.ppf(0.999, n)).
double Chi2_999(int n) {
  static const double q[] = {0, 10.83, 13.82, 16.27, 18.47, 20.52, 22.46, 24.32, 26.12, 27.88, 29.59, 31.26, 32.91,
                             34.53, 36.12, 37.70, 39.25, 40.79, 42.31, 43.82, 45.31, 46.80, 48.27, 49.73, 51.18,
                             52.62, 54.05, 55.48, 56.89, 58.30, 59.70, 61.10, 62.49, 63.87, 65.25, 66.62, 67.99,
                             69.35, 70.70, 72.05, 73.40};
  return n < static_cast<int>(sizeof q / sizeof q[0]) ? q[n] : -1;
}

// Every error within 4.5 of its sigma and the NEES of all of them (with result.yaml's covariance) within its 99.9 %
// bound; `label` prefixes the printed rows.
void ExpectConsistent(const rigcal::Result& r, const std::vector<std::string>& names, const std::vector<double>& errs,
                      const std::string& label) {
  const int n = static_cast<int>(names.size());
  Eigen::VectorXd e(n);
  Eigen::MatrixXd P(n, n);
  for (int a = 0; a < n; ++a) {
    e[a] = errs[a];
    const double s = *r.Find(names[a])->sigma;
    std::printf("%s %-18s error %+.3e  sigma %.3e  z %+.2f\n", label.c_str(), names[a].c_str(), errs[a], s, errs[a] / s);
    EXPECT_LT(std::abs(errs[a]), 4.5 * s) << names[a];
    for (int b = 0; b < n; ++b) {
      const auto fa = std::find(r.covariance_names.begin(), r.covariance_names.end(), names[a]);
      const auto fb = std::find(r.covariance_names.begin(), r.covariance_names.end(), names[b]);
      ASSERT_TRUE(fa != r.covariance_names.end() && fb != r.covariance_names.end()) << names[a] << " " << names[b];
      P(a, b) = r.covariance(fa - r.covariance_names.begin(), fb - r.covariance_names.begin());
    }
  }
  const double nees = e.dot(P.ldlt().solve(e));
  std::printf("%s: NEES %.2f for %d estimates (99.9 %% bound %.2f)\n", label.c_str(), nees, n, Chi2_999(n));
  ASSERT_GT(Chi2_999(n), 0);
  EXPECT_LT(nees, Chi2_999(n));
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// `text` with each `from` replaced by its `to` (every `from` must occur).
std::string Edited(std::string text, const std::vector<std::pair<std::string, std::string>>& edits) {
  for (const auto& [from, to] : edits) {
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
  }
  return text;
}

// configs/sim/stations_<config>.yaml simulated and solved; the result folder is returned in *out_dir. With
// `sim_text`, that simulation configuration instead (written into the test's folder), and with `solve_text` a
// solve configuration (otherwise none: the dataset chooses hand_eye's shipped one).
void SimulateSolveCheck(const std::string& rig, const std::string& config = "", std::string* out_dir = nullptr,
                        const std::string& sim_text = "", const std::string& solve_text = "") {
  const std::string name = config.empty() ? rig : config;
  const std::string data = rigcal_test::FreshDir("stations_" + name), out = data + "_out";
  if (out_dir) *out_dir = out;
  fs::remove_all(out);
  std::string sim = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/stations_" + name + ".yaml";
  std::string solve_cfg;
  if (!sim_text.empty() || !solve_text.empty()) {
    const std::string cfg_dir = data + "_cfg";
    fs::remove_all(cfg_dir);
    fs::create_directories(cfg_dir);
    if (!sim_text.empty()) {
      sim = cfg_dir + "/sim.yaml";
      rigcal_test::WriteText(sim, sim_text);
    }
    if (!solve_text.empty()) {
      rigcal_test::WriteText(cfg_dir + "/solve.yaml", solve_text);
      solve_cfg = " --config " + cfg_dir + "/solve.yaml";
    }
  }
  ASSERT_EQ(rigcal_test::RunRigcal("simulate " + sim + " --out " + data + " --quiet"), 0);
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml" + solve_cfg + " --out " + out + " --quiet"), 0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  EXPECT_EQ(r.method, "hand_eye");
  EXPECT_EQ(r.extra["rig"].as<std::string>(), rig);
  const std::vector<rigcal::TruthValue> truth = rigcal::ReadTruth(data + "/ground_truth.yaml");
  std::vector<std::string> names;
  std::vector<double> errs;
  std::vector<std::string> poses;  // T_tool_cam, T_base_target (eye_to_hand: T_base_cam, T_tool_target), T_cam0_camK
  for (const auto& t : truth) {
    const rigcal::Estimate* e = r.Find(t.name);
    ASSERT_NE(e, nullptr) << t.name;
    if (!e->sigma) continue;  // held (k3 by the lens selection)
    double err = t.value - e->value;
    const bool pose = t.name.rfind("T_", 0) == 0;
    if (pose && t.name.size() > 3 && t.name.compare(t.name.size() - 3, 2, ".r") == 0) {  // rotations below
      if (t.name.back() == 'x') poses.push_back(t.name.substr(0, t.name.size() - 3));
      continue;
    }
    names.push_back(t.name);
    errs.push_back(err);
  }
  EXPECT_GE(poses.size(), 2u);
  // Rotations as the left-perturbation error Log(R_true R_est^T), the covariance's tangent.
  for (const std::string& pre : poses) {
    Eigen::Vector3d rt, re;
    for (int k = 0; k < 3; ++k) {
      const std::string n = std::string(pre) + ".r" + "xyz"[k];
      for (const auto& t : truth)
        if (t.name == n) rt[k] = t.value;
      re[k] = r.Find(n)->value;
    }
    const Eigen::Vector3d phi = rigcal::RotationErrorLeft(rigcal::ExpQ(rt), rigcal::ExpQ(re));
    for (int k = 0; k < 3; ++k) {
      names.push_back(std::string(pre) + ".r" + "xyz"[k]);
      errs.push_back(phi[k]);
    }
  }
  ExpectConsistent(r, names, errs, rig + (config.empty() ? "" : " " + config));
}

TEST(StationSim, EyeToHandStationsSimulatedAndSolvedThroughTheCommandsRecoverTheTruth) {
  SimulateSolveCheck("eye_to_hand");
}

TEST(StationSim, EyeInHandStationsSimulatedAndSolvedThroughTheCommandsRecoverTheTruth) {
  SimulateSolveCheck("eye_in_hand");
}

// A stereo head on the tool (configs/sim/stations_stereo.yaml: camera 1 12 cm beside camera 0), `rigcal solve`
// without --config (hand_eye with several cameras, the shipped configs/hand_eye.yaml): both cameras' intrinsics,
// T_tool_cam, T_base_target and T_cam0_cam1 within 4.5 sigma of the truth, the NEES of all 34 within its bound;
// the result lists both cameras and every station once; the stereo pose is far better determined than either
// camera's hand-eye pose (the robot's noise enters T_tool_cam, not T_cam0_cam1).
TEST(StationSim, StereoHeadAtStationsRecoversBothCamerasAndTheirRelativePose) {
  std::string out;
  SimulateSolveCheck("eye_in_hand", "stereo", &out);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  ASSERT_TRUE(r.extra["cameras"]);
  EXPECT_EQ(r.extra["cameras"].size(), 2u);
  EXPECT_EQ(r.extra["stations"].size(), 20u);
  EXPECT_EQ(r.solver["problem"].as<std::string>(), "hand_eye");
  EXPECT_EQ(r.solver["robot_poses"].as<std::string>(), "estimated");
  for (const char* ax : {"tx", "ty"})
    EXPECT_LT(*r.Find(std::string("T_cam0_cam1.") + ax)->sigma, 0.2 * *r.Find(std::string("T_tool_cam.") + ax)->sigma)
        << ax;
  EXPECT_NE(r.Find("cam1.camera.fx"), nullptr);
  EXPECT_TRUE(fs::exists(out + "/residuals_cam1.csv"));
}

// hand_eye `intrinsics: fixed` holds given intrinsics, and nominal.camera.intrinsics are camera 0's: camera 1's are
// the dataset's more_cameras[0].nominal_intrinsics. Without them: exit 2 naming the key, nothing written; with them
// (the simulation's true values written into problem.yaml): both cameras held at their values, no sigma.
TEST(StationSim, StereoHandEyeWithFixedIntrinsicsHoldsEachCamerasOwnOrSaysSo) {
  const std::string data = rigcal_test::FreshDir("stations_stereo_fixed"), out = data + "_out", cfg = data + "_cfg";
  fs::remove_all(out);
  fs::remove_all(cfg);
  fs::create_directories(cfg);
  ASSERT_EQ(rigcal_test::RunRigcal("simulate " + std::string(RIGCAL_SOURCE_DIR) +
                                   "/configs/sim/stations_stereo.yaml --out " + data + " --quiet"),
            0);
  rigcal_test::WriteText(
      cfg + "/fixed.yaml",
      Edited(ReadText(std::string(RIGCAL_SOURCE_DIR) + "/configs/hand_eye.yaml"),
             {{"intrinsics: dataset ", "intrinsics: fixed "},
              {"format: rigcal-hand-eye-1\n",
               "format: rigcal-hand-eye-1\nnominal:\n  camera.intrinsics: [800, 805, 640, 480, -0.2, 0.05, 0.001, "
               "-0.0005, 0.0]\n"}}));
  EXPECT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --config " + cfg + "/fixed.yaml --out " + out +
                                   " --quiet"),
            2);
  EXPECT_FALSE(fs::exists(out));
  const std::string problem = ReadText(data + "/problem.yaml");
  rigcal_test::WriteText(
      data + "/problem.yaml",
      Edited(problem, {{"    detections: cam1_corners.csv\n",
                        "    detections: cam1_corners.csv\n    nominal_intrinsics:\n      model: pinhole-radtan\n"
                        "      values: [790, 792, 650, 470, -0.18, 0.04, -0.0008, 0.0004, 0.0]\n"
                        "      source: \"the simulation's truth\"\n"}}));
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --config " + cfg + "/fixed.yaml --out " + out +
                                   " --quiet"),
            0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  ASSERT_NE(r.Find("cam1.camera.fx"), nullptr);
  EXPECT_EQ(r.Find("cam1.camera.fx")->value, 790.0);
  EXPECT_FALSE(r.Find("cam1.camera.fx")->sigma.has_value());
  EXPECT_EQ(r.Find("camera.cx")->value, 640.0);
  ASSERT_TRUE(r.Find("T_cam0_cam1.tx")->sigma.has_value());
  EXPECT_NEAR(r.Find("T_cam0_cam1.tx")->value, 0.12, 4.5 * *r.Find("T_cam0_cam1.tx")->sigma);
}

// The other layouts of the rig's station chain through the commands: a second camera fixed beside the first in the
// cell (eye_to_hand) with exact robot poses (the simulated controller noiseless, robot_poses: exact), and the
// stereo head on a bent board (the shipped target_warp: auto choosing the warp for the board both cameras see).
// Every estimate within 4.5 sigma and the NEES within its bound in both.
TEST(StationSim, StereoRigsEyeToHandWithExactPosesAndOnAWarpedBoardRecoverTheTruth) {
  const std::string cfg = std::string(RIGCAL_SOURCE_DIR) + "/configs/";
  const std::string camera1 =
      "more_cameras:\n  - {width: 1280, height: 960, intrinsics: [790, 792, 650, 470, -0.18, 0.04, -0.0008, 0.0004, "
      "0.0], T_cam0_cam: [-0.15, 0.01, 0.02, -0.02, 0.05, 0.01]}\ntarget:";
  SimulateSolveCheck(
      "eye_to_hand", "eye_to_hand_stereo_exact", nullptr,
      Edited(ReadText(cfg + "sim/stations_eye_to_hand.yaml"),
             {{"name: stations_eye_to_hand", "name: stations_eye_to_hand_stereo_exact"},
              {"target:", camera1},
              {"robot_noise: {rotation_rad: 0.0035, position_m: 0.002}", "robot_noise: {rotation_rad: 0, position_m: 0}"}}),
      Edited(ReadText(cfg + "hand_eye.yaml"), {{"robot_poses: estimated", "robot_poses: exact"}}));
  std::string out;
  SimulateSolveCheck("eye_in_hand", "stereo_warped", &out,
                     Edited(ReadText(cfg + "sim/stations_stereo.yaml"),
                            {{"name: stations_stereo", "name: stations_stereo_warped"},
                             {"target: {cols: 10, rows: 8, square: 0.04}",
                              "target: {cols: 10, rows: 8, square: 0.04, warp: [0.0015, -0.001]}"}}));
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  ASSERT_TRUE(r.extra["warp_selection"]);
  EXPECT_EQ(r.extra["warp_selection"]["chosen"].as<std::string>().rfind("warped", 0), 0u);
  EXPECT_GT(r.extra["warp_selection"]["bic_flat_minus_warped"].as<double>(), 100.0);
  EXPECT_NE(r.Find("target.warp_x"), nullptr);
}

// A board bent by 1.5 / -1.0 mm (configs/sim/stations_warped.yaml), its images solved as a user would calibrate the
// camera: `rigcal solve --config configs/camera_only.yaml` (target_warp: auto). The warp is chosen, and the warp and
// every intrinsic come back within 4.5 sigma of ground_truth.yaml, their NEES within its bound; with the board
// taken as flat (target_warp: none) the same corners fit worse by far more than chance (BIC).
TEST(StationSim, WarpedBoardSimulatedAndSolvedCameraOnlyThroughTheCommandsRecoversTheWarp) {
  const std::string data = rigcal_test::FreshDir("stations_warped"), out = data + "_out";
  fs::remove_all(out);
  ASSERT_EQ(rigcal_test::RunRigcal("simulate " + std::string(RIGCAL_SOURCE_DIR) +
                                   "/configs/sim/stations_warped.yaml --out " + data + " --quiet"),
            0);
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                                   "/configs/camera_only.yaml --out " + out + " --quiet"),
            0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  EXPECT_EQ(r.method, "camera_only");
  ASSERT_TRUE(r.extra["warp_selection"]);
  std::printf("target: %s, BIC flat - warped %.1f\n", r.extra["warp_selection"]["chosen"].as<std::string>().c_str(),
              r.extra["warp_selection"]["bic_flat_minus_warped"].as<double>());
  EXPECT_GT(r.extra["warp_selection"]["bic_flat_minus_warped"].as<double>(), 100.0);
  const std::vector<rigcal::TruthValue> truth = rigcal::ReadTruth(data + "/ground_truth.yaml");
  std::vector<std::string> names;
  std::vector<double> errs;
  bool saw_warp = false;
  for (const auto& t : truth) {
    const rigcal::Estimate* e = r.Find(t.name);
    if (t.name.rfind("camera.", 0) != 0 && t.name.rfind("target.", 0) != 0) continue;  // the hand-eye poses
    ASSERT_NE(e, nullptr) << t.name;
    if (!e->sigma) continue;  // k3, held by the lens selection
    saw_warp = saw_warp || t.name == "target.warp_x";
    names.push_back(t.name);
    errs.push_back(e->value - t.value);
  }
  ASSERT_TRUE(saw_warp) << "ground_truth.yaml has no target.warp_x";
  EXPECT_EQ(names.size(), 10u);  // 8 intrinsics (k3 held) and the warp's two
  ExpectConsistent(r, names, errs, "warped camera_only");
}

// The same bent board at eye-in-hand stations, `rigcal solve` without --config (hand_eye, the shipped
// configs/hand_eye.yaml: target_warp: auto): T_tool_cam, T_base_target, the intrinsics and the warp within 4.5 sigma,
// NEES within its bound.
TEST(StationSim, WarpedBoardAtStationsHandEyeRecoversTheWarpWithTheHandEye) {
  std::string out;
  SimulateSolveCheck("eye_in_hand", "warped", &out);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  ASSERT_TRUE(r.extra["warp_selection"]);
  EXPECT_NE(r.Find("target.warp_x"), nullptr);
}

// A fisheye lens (equidistant, 153 deg across, corners up to 78 deg off the axis) at eye-in-hand stations: every
// estimate within 4.5 sigma and the NEES within its bound (above); then `rigcal export --format opencv` read back by
// cv::FileStorage projects with cv::fisheye::projectPoints to within 1e-6 px of rigcal's own projection, at points
// up to 75 deg off the axis; the ros export says equidistant; mrcal, which has no such model, is refused.
TEST(StationSim, FisheyeStationsRecoverTheLensAndItsOpenCvExportProjectsAsRigcalDoes) {
  std::string out;
  SimulateSolveCheck("eye_in_hand", "fisheye", &out);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  ASSERT_NE(r.Find("camera.k4"), nullptr);
  ASSERT_EQ(rigcal_test::RunRigcal("export " + out + "/result.yaml --format opencv --out " + out + "/cv.yaml"), 0);
  cv::FileStorage fs(out + "/cv.yaml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["distortion_model"]), "fisheye");
  cv::Mat K, D;
  fs["camera_matrix"] >> K;
  fs["distortion_coefficients"] >> D;
  ASSERT_EQ(D.total(), 4u);
  double intr[9] = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2),
                    D.at<double>(0),    D.at<double>(1),    D.at<double>(2),    D.at<double>(3), 0.0};
  for (const char* n : {"camera.fx", "camera.k1", "camera.k3"}) ASSERT_NE(r.Find(n), nullptr) << n;
  EXPECT_NEAR(intr[0], r.Find("camera.fx")->value, 1e-9);
  EXPECT_NEAR(intr[6], r.Find("camera.k3")->value, 1e-15);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i <= 15; ++i)
    for (int k = 0; k < 12; ++k) {
      const double theta = i * 75.0 / 15 * M_PI / 180, phi = k * M_PI / 6;
      pts.emplace_back(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    }
  std::vector<cv::Point2d> cv_uv;
  cv::fisheye::projectPoints(pts, cv_uv, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
  double worst = 0;
  for (size_t j = 0; j < pts.size(); ++j) {
    double uv[2];
    ASSERT_TRUE(rigcal::Project(rigcal::LensModel::kEquidistant, intr, Eigen::Vector3d(pts[j].x, pts[j].y, pts[j].z),
                                uv));
    worst = std::max(worst, std::hypot(uv[0] - cv_uv[j].x, uv[1] - cv_uv[j].y));
  }
  std::printf("fisheye: cv::fisheye::projectPoints vs rigcal at %zu points up to 75 deg: worst %.3g px\n", pts.size(),
              worst);
  EXPECT_LT(worst, 1e-6);
  ASSERT_EQ(rigcal_test::RunRigcal("export " + out + "/result.yaml --format ros --out " + out + "/ros.yaml"), 0);
  std::ifstream ros(out + "/ros.yaml");
  const std::string ros_text((std::istreambuf_iterator<char>(ros)), std::istreambuf_iterator<char>());
  EXPECT_NE(ros_text.find("distortion_model: equidistant"), std::string::npos) << ros_text;
  EXPECT_EQ(rigcal_test::RunRigcal("export " + out + "/result.yaml --format mrcal --out " + out + "/m.cameramodel"), 2);
  EXPECT_FALSE(fs::exists(out + "/m.cameramodel"));
}

TEST(StationSim, BadConfigurationIsExitTwoNamingTheKeyAndWritesNothing) {
  const std::string dir = rigcal_test::FreshDir("stations_bad");
  fs::create_directories(dir);
  std::ifstream in(std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/stations_eye_to_hand.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"stations: 20", "stations: 2"}, {"T_base_cam:", "T_tool_cam:"}, {"seed: 1", "seed: 1\ncolour: red"}}) {
    std::string bad = text;
    bad.replace(bad.find(from), from.size(), to);
    rigcal_test::WriteText(dir + "/bad.yaml", bad);
    EXPECT_EQ(rigcal_test::RunRigcal("simulate " + dir + "/bad.yaml --out " + dir + "/out --quiet"), 2) << to;
    EXPECT_FALSE(fs::exists(dir + "/out")) << to;
  }
  // more_cameras: entries checked as camera: (and their pose as a pose key).
  const std::string stereo = ReadText(std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/stations_stereo.yaml");
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"intrinsics: [790", "intrinsics: [-790"},
           {"    height: 960\n", "    height: 960\n    colour: red\n"},
           {"T_cam0_cam: [0.12, 0.002", "T_cam0_cam: [0.12, .nan"},
           {"  - width: 1280\n    height: 960\n    intrinsics: [790, 792, 650, 470, -0.18, 0.04, -0.0008, 0.0004, 0.0]\n"
            "    T_cam0_cam: [0.12, 0.002, -0.001, 0.01, -0.03, 0.02]   # camera 1 in camera 0: a 12 cm baseline along x\n",
            "  []\n"}}) {
    rigcal_test::WriteText(dir + "/bad.yaml", Edited(stereo, {{from, to}}));
    EXPECT_EQ(rigcal_test::RunRigcal("simulate " + dir + "/bad.yaml --out " + dir + "/out --quiet"), 2) << to;
    EXPECT_FALSE(fs::exists(dir + "/out")) << to;
  }
}

}  // namespace
