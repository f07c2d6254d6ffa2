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
                             34.53, 36.12, 37.70, 39.25, 40.79, 42.31, 43.82, 45.31, 46.80, 48.27};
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

// configs/sim/stations_<config>.yaml simulated and solved; the result folder is returned in *out_dir.
void SimulateSolveCheck(const std::string& rig, const std::string& config = "", std::string* out_dir = nullptr) {
  const std::string name = config.empty() ? rig : config;
  const std::string data = rigcal_test::FreshDir("stations_" + name), out = data + "_out";
  if (out_dir) *out_dir = out;
  fs::remove_all(out);
  ASSERT_EQ(rigcal_test::RunRigcal("simulate " + std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/stations_" + name +
                                   ".yaml --out " + data + " --quiet"),
            0);
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --out " + out + " --quiet"), 0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  EXPECT_EQ(r.method, "hand_eye");
  EXPECT_EQ(r.extra["rig"].as<std::string>(), rig);
  const std::vector<rigcal::TruthValue> truth = rigcal::ReadTruth(data + "/ground_truth.yaml");
  std::vector<std::string> names;
  std::vector<double> errs;
  for (const auto& t : truth) {
    const rigcal::Estimate* e = r.Find(t.name);
    ASSERT_NE(e, nullptr) << t.name;
    if (!e->sigma) continue;  // held (k3 by the lens selection)
    double err = t.value - e->value;
    if (t.name.find(".r") != std::string::npos && t.name.rfind("camera.", 0) != 0) continue;  // rotations below
    names.push_back(t.name);
    errs.push_back(err);
  }
  // Rotations as the left-perturbation error Log(R_true R_est^T), the covariance's tangent.
  for (const char* pre : {rig == "eye_to_hand" ? "T_base_cam" : "T_tool_cam",
                          rig == "eye_to_hand" ? "T_tool_target" : "T_base_target"}) {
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
  ExpectConsistent(r, names, errs, rig);
}

TEST(StationSim, EyeToHandStationsSimulatedAndSolvedThroughTheCommandsRecoverTheTruth) {
  SimulateSolveCheck("eye_to_hand");
}

TEST(StationSim, EyeInHandStationsSimulatedAndSolvedThroughTheCommandsRecoverTheTruth) {
  SimulateSolveCheck("eye_in_hand");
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
}

}  // namespace
