// Real data with published answers (skipped with a message when the data is absent):
//  - OpenCV's left*.jpg (Debian opencv-doc): camera_only against cv::calibrateCamera on the same detections;
//  - Bouguet's calib_example (clicked corners): camera_only against the toolbox's values and error bars;
//  - ViSP's eye-in-hand data: hand_eye against ViSP's eMc and rMo.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <regex>
#include <sstream>

#include "rigcal/import/import.h"
#include "rigcal/core/lie.h"
#include "rigcal/models/camera.h"
#include "static_test_util.h"

namespace fs = std::filesystem;

namespace {

using rigcal::Dataset;
using rigcal::Pose;
using rigcal_test::Get;
using rigcal_test::Sigma;

const char* kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";

// Imports, writes and validates (rigcal validate must accept it); returns the dataset as loaded back.
Dataset WriteAndLoad(const rigcal::ImportOutput& imp, const std::string& name) {
  const std::string out = rigcal_test::FreshDir(name);
  rigcal::WriteImport(imp, out);
  EXPECT_EQ(rigcal_test::RunRigcal("validate " + out + "/problem.yaml"), 0) << "rigcal validate rejected " << out;
  EXPECT_TRUE(fs::exists(out + "/import_log.yaml"));
  return rigcal::LoadDataset(out + "/problem.yaml");
}

// Another tool's model and estimator: exactly these entries held, every corner used.
rigcal::StaticConfig CameraOnly(std::vector<std::string> fixed) {
  rigcal::StaticConfig c;
  c.kind = rigcal::StaticKind::kCameraOnly;
  c.fixed_intrinsics = std::move(fixed);
  c.select_lens = false;
  c.outliers.enabled = false;
  c.quiet = true;
  return c;
}

TEST(RealData, OpenCvLeftImagesCameraOnlyAgreesWithCalibrateCamera) {
  if (!fs::exists(std::string(kOpenCvData) + "/left01.jpg"))
    GTEST_SKIP() << kOpenCvData << "/left01.jpg absent: apt-get install opencv-doc (scripts/setup does)";
  rigcal::ImportOptions o;
  o.glob = "left??.jpg";
  o.board.cols = 9;
  o.board.rows = 6;
  o.board.square = 0.025;
  o.quiet = true;
  const rigcal::ImportOutput imp = rigcal::ImportImages(kOpenCvData, o);
  const Dataset d = WriteAndLoad(imp, "left");
  std::printf("left*.jpg: %zu images, %zu with the board\n", imp.log.size(), d.images.size());
  for (const auto& e : imp.log)
    if (e.status != "used") std::printf("  skipped %s: %s\n", e.file.c_str(), e.reason.c_str());
  ASSERT_GE(d.images.size(), 10u);
  // cv::calibrateCamera on the same detections, same model (5 coefficients, k3 free), converged tightly.
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> pix;
  for (const auto& im : d.images) {
    std::vector<cv::Point3f> ob;
    std::vector<cv::Point2f> px;
    for (size_t j = 0; j < im.ids.size(); ++j) {
      const Eigen::Vector3d& X = d.target.points[im.ids[j]];
      ob.emplace_back(X.x(), X.y(), X.z());
      px.emplace_back(im.uv[j].x(), im.uv[j].y());
    }
    obj.push_back(ob);
    pix.push_back(px);
  }
  cv::Mat K, dist, sd_in, sd_ex, per_view;
  std::vector<cv::Mat> rv, tv;
  const double cv_rms = cv::calibrateCamera(obj, pix, cv::Size(d.camera.width, d.camera.height), K, dist, rv, tv, sd_in,
                                            sd_ex, per_view, 0,
                                            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 500, DBL_EPSILON));
  const rigcal::Result r = rigcal::SolveStatic(d, CameraOnly({}));
  const double cvv[9] = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2),
                         dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3),
                         dist.at<double>(4)};
  std::printf("%-10s %14s %14s %12s %12s %12s %8s\n", "", "rigcal", "calibrateCam", "difference", "sigma", "cv stdDev",
              "ratio");
  for (int k = 0; k < 9; ++k) {
    const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
    const double diff = Get(r, n).value - cvv[k];
    const double cv_sd = sd_in.at<double>(k);  // OpenCV order: fx fy cx cy k1 k2 p1 p2 k3 (as rigcal)
    std::printf("%-10s %14.8g %14.8g %+12.3e %12.4e %12.4e %8.4f\n", n.c_str(), Get(r, n).value, cvv[k], diff,
                Sigma(r, n), cv_sd, Sigma(r, n) / cv_sd);
    EXPECT_LT(std::abs(diff), k < 4 ? 0.05 : 1e-3) << n;
  }
  // OpenCV's RMS is per corner (sqrt(sum |e|^2 / N)); rigcal's per component (sqrt(sum |e|^2 / 2N)).
  const double rms_corner = r.residuals.at("camera").rms * std::sqrt(2.0);
  std::printf("RMS per corner: rigcal %.6f px, calibrateCamera %.6f px; sigma_px %.4f\n", rms_corner, cv_rms,
              r.extra["noise"]["corner_px"].as<double>());
  EXPECT_NEAR(rms_corner, cv_rms, 1e-3);
  // The older sample's calibration (FIX_ASPECT_RATIO, its own detections): reported only.
  cv::FileStorage fsy(std::string(kOpenCvData) + "/left_intrinsics.yml", cv::FileStorage::READ);
  if (fsy.isOpened()) {
    cv::Mat K0, d0;
    fsy["camera_matrix"] >> K0;
    fsy["distortion_coefficients"] >> d0;
    const double ref[9] = {K0.at<double>(0, 0), K0.at<double>(1, 1), K0.at<double>(0, 2), K0.at<double>(1, 2),
                           d0.at<double>(0),    d0.at<double>(1),    d0.at<double>(2),    d0.at<double>(3),
                           d0.at<double>(4)};
    std::printf("difference to left_intrinsics.yml (FIX_ASPECT_RATIO, RMS %.4f px):\n", (double)fsy["avg_reprojection_error"]);
    for (int k = 0; k < 9; ++k) {
      const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
      std::printf("  %-10s %+12.4e  (%.2f sigma)\n", n.c_str(), Get(r, n).value - ref[k],
                  (Get(r, n).value - ref[k]) / Sigma(r, n));
    }
  }
}

TEST(RealData, BouguetCalibExampleMatchesTheToolbox) {
  const std::string dir = rigcal_test::SharedData("bouguet_calib_example");
  if (!fs::exists(dir + "/corners.csv")) GTEST_SKIP() << dir << "/corners.csv absent (../shared/data not beside the checkout)";
  rigcal::ImportOptions o;
  o.quiet = true;
  const Dataset d = WriteAndLoad(rigcal::ImportBouguet(dir, o), "bouguet");
  EXPECT_EQ(d.images.size(), 20u);
  EXPECT_EQ(d.target.type, "checkerboard");
  EXPECT_EQ(d.target.cols, 13);
  EXPECT_EQ(d.target.rows, 12);
  EXPECT_NEAR(d.target.square, 0.030, 1e-12);
  // The configuration named in the README for the toolbox's model (k3 held, every corner used).
  rigcal::StaticConfig c = rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only_bouguet.yaml");
  c.quiet = true;
  const rigcal::Result r = rigcal::SolveStatic(d, c);
  // The toolbox's result (Calib_Results_old1.mat, README of the data folder): values and *_error (~3 sigma).
  const char* names[8] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};
  const double ref[8] = {657.46236, 657.94604, 303.13743, 242.56993, -0.254025, 0.121428, -0.000209, 0.0000196};
  const double err3[8] = {0.31817, 0.34044, 0.64678, 0.59215, 0.0024826, 0.0098631, 0.00013383, 0.00013217};
  // The toolbox's errors are the model's (independent corner errors); rigcal's reported sigmas are widened where
  // the images disagree by more than that (covariance.time_correlation, shipped): the model's sigma is the reported
  // one over its factor in time_correlation.sigma_factors_with_correlated.
  const YAML::Node factors = r.extra["time_correlation"]["sigma_factors_with_correlated"];
  ASSERT_TRUE(factors.IsMap());
  std::printf("%-6s %14s %14s %12s %12s %12s %8s %9s\n", "", "rigcal", "toolbox", "difference", "model sigma",
              "error/3", "ratio", "widened");
  for (int k = 0; k < 8; ++k) {
    const std::string n = std::string("camera.") + names[k];
    const double diff = Get(r, n).value - ref[k];
    const double f = factors[n] ? factors[n].as<double>() : 1.0;
    const double model = Sigma(r, n) / f;
    std::printf("%-6s %14.8g %14.8g %+12.3e %12.4e %12.4e %8.4f %8.2fx\n", names[k], Get(r, n).value, ref[k], diff,
                model, err3[k] / 3, model / (err3[k] / 3), f);
    EXPECT_LT(std::abs(diff), k < 4 ? 0.05 : 1e-4) << n;
    EXPECT_NEAR(model / (err3[k] / 3), 1.0, 0.10) << n;
    EXPECT_GE(f, 1.0) << n;
  }
  std::printf("pixel noise: rigcal %.5f px (sqrt(chi2 / (2N - n))), toolbox err_std [0.11688 0.11499]\n",
              r.extra["noise"]["corner_px"].as<double>());
}

// ViSP's franka_camera.xml: <px>, <py>, <u0>, <v0>.
bool ReadVispIntrinsics(const std::string& file, double* in) {
  std::ifstream f(file);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  const char* tags[4] = {"px", "py", "u0", "v0"};
  for (int k = 0; k < 4; ++k) {
    std::smatch m;
    if (!std::regex_search(s, m, std::regex(std::string("<") + tags[k] + ">([^<]+)</"))) return false;
    in[k] = std::stod(m[1].str());
  }
  return true;
}

// The ViSP hand-eye configuration: ViSP's intrinsics (`nominal`) fixed or as the start, k3 held.
rigcal::StaticConfig VispHandEyeConfig(const double* nominal, bool fixed) {
  rigcal::StaticConfig c;
  c.kind = rigcal::StaticKind::kHandEye;
  c.estimate_intrinsics = !fixed;
  c.nominal_intrinsics = Eigen::Map<const Eigen::VectorXd>(nominal, 9);
  c.fixed_intrinsics = {"k3"};
  c.select_lens = false;
  c.outliers.enabled = false;
  c.quiet = true;
  return c;
}

void PrintPoseSigmas(const rigcal::Result& r) {
  for (const char* pre : {"T_tool_cam", "T_base_target"})
    std::printf("  %s sigma: t (%.3f %.3f %.3f) mm, r (%.4f %.4f %.4f) deg\n", pre,
                1e3 * Sigma(r, std::string(pre) + ".tx"), 1e3 * Sigma(r, std::string(pre) + ".ty"),
                1e3 * Sigma(r, std::string(pre) + ".tz"), Sigma(r, std::string(pre) + ".rx") * 180 / M_PI,
                Sigma(r, std::string(pre) + ".ry") * 180 / M_PI, Sigma(r, std::string(pre) + ".rz") * 180 / M_PI);
}

TEST(RealData, VispEyeInHandPixelOptimumReprojectsBetterThanViSPsAnswerAndLiesNearIt) {
  const std::string dir = rigcal_test::SharedData("visp_eye_in_hand");
  if (!fs::exists(dir + "/chessboard-data.txt")) GTEST_SKIP() << dir << " absent (../shared/data not beside the checkout)";
  rigcal::ImportOptions o;
  o.quiet = true;
  const rigcal::ImportOutput imp = rigcal::ImportVisp(dir, o);
  const Dataset d = WriteAndLoad(imp, "visp");
  EXPECT_TRUE(d.robot_discrete);
  EXPECT_EQ(d.robot.size(), 8u);
  std::printf("ViSP: %zu of 8 images with the 9x6 board\n", d.images.size());
  double nominal[9] = {0};
  ASSERT_TRUE(ReadVispIntrinsics(dir + "/franka_camera.xml", nominal));
  // ViSP's published result (tutorial-calibration-extrinsic-eye-in-hand.dox): eMc and rMo.
  const Pose eMc = Pose::FromRotVec(Eigen::Vector3d(0.001783530191, 0.009173747947, 1.581782359),
                                    Eigen::Vector3d(0.05771519632, -0.03392488515, -0.04227690244));
  const Pose rMo = Pose::FromRotVec(Eigen::Vector3d(2.22636085, -2.213916548, 0.02071766945),
                                    Eigen::Vector3d(0.5364858483, 0.123945742, 0.09155742609));
  for (bool fixed : {true, false}) {
    const rigcal::Result r = rigcal::SolveStatic(d, VispHandEyeConfig(nominal, fixed));
    const Pose tc = rigcal_test::PoseOf(r, "T_tool_cam"), bt = rigcal_test::PoseOf(r, "T_base_target");
    const double dt_tc = (tc.p - eMc.p).norm(), dr_tc = rigcal::RotationErrorLeft(eMc.q, tc.q).norm() * 180 / M_PI;
    const double dt_bt = (bt.p - rMo.p).norm(), dr_bt = rigcal::RotationErrorLeft(rMo.q, bt.q).norm() * 180 / M_PI;
    std::printf("intrinsics %s: T_tool_cam - eMc: %.3f mm, %.4f deg; T_base_target - rMo: %.3f mm, %.4f deg; "
                "sigma_px %.4f, RMS %.4f px\n",
                fixed ? "fixed (ViSP's)" : "estimated", 1e3 * dt_tc, dr_tc, 1e3 * dt_bt, dr_bt,
                r.extra["noise"]["corner_px"].as<double>(), r.residuals.at("camera").rms);
    PrintPoseSigmas(r);
    if (fixed) {
      // rigcal minimises the reprojection error with the robot poses taken as exact; ViSP's VVS minimises
      // pose-level AX = XB errors. On ViSP's corners rigcal's answer must reproject better than ViSP's (it is
      // the optimum of that cost), and lie near ViSP's (a convention error -- theta-u, a flipped board, the
      // pose direction -- would put it decimetres or tens of degrees away).
      double ss = 0;
      long n = 0;
      for (size_t i = 0; i < d.images.size(); ++i) {
        const Pose T_ct = (d.robot[i].T_base_tool * eMc).Inverse() * rMo;
        for (size_t j = 0; j < d.images[i].ids.size(); ++j) {
          double uv[2];
          ASSERT_TRUE(rigcal::Project(rigcal::LensModel::kPinholeRadTan, nominal,
                                      Eigen::Vector3d(T_ct * d.target.points[d.images[i].ids[j]]), uv));
          ss += (Eigen::Vector2d(uv[0], uv[1]) - d.images[i].uv[j]).squaredNorm();
          n += 2;
        }
      }
      const double visp_rms = std::sqrt(ss / n);
      std::printf("  reprojection RMS per component: rigcal %.4f px, ViSP's eMc + rMo %.4f px\n",
                  r.residuals.at("camera").rms, visp_rms);
      EXPECT_LT(r.residuals.at("camera").rms, visp_rms);
      EXPECT_LT(dt_tc, 0.010);
      EXPECT_LT(dr_tc, 5.0);
      EXPECT_LT(dt_bt, 0.015);
    } else {
      for (const char* n : {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"})
        std::printf("  camera.%-3s %12.6g  sigma %10.4g  (ViSP nominal %g)\n", n, Get(r, std::string("camera.") + n).value,
                    Sigma(r, std::string("camera.") + n),
                    std::string(n) == "fx" ? nominal[0] : std::string(n) == "fy" ? nominal[1]
                                                         : std::string(n) == "cx" ? nominal[2]
                                                         : std::string(n) == "cy" ? nominal[3] : 0.0);
      EXPECT_EQ(Get(r, "camera.fx").status, "estimated");
    }
  }
}

// The acceptance figure: T_tool_cam within 2 mm and 0.2 deg of ViSP's eMc, T_base_target within 3 mm of
// its rMo, with ViSP's intrinsics fixed. Conventions checked first: cv::calibrateHandEye on solvePnP poses from
// the same corners (gripper2base = the robot poses, target2cam = T_cam_target) reproduces eMc to a fraction of a
// millimetre with Park's and Tsai's methods, so eMc is T_tool_cam (not its inverse), theta-u is the rotation
// vector and the board frame is the same (rMo = mean of the per-image T_base_tool T_tool_cam T_cam_target).
// With the robot poses taken as exact the pixel optimum lies 5.3 mm / 3.3 deg from eMc: the stations disagree
// with the images by about 3 mm / 0.3 deg (ViSP's own scatter of the per-image rMo: 5.4 mm / 0.46 deg), so they
// are measurements: robot_poses: estimated, with the pixel and robot noise as variance components.
TEST(RealData, VispEyeInHandWithRobotPoseNoiseWithinTwoMillimetresOfEMc) {
  const std::string dir = rigcal_test::SharedData("visp_eye_in_hand");
  if (!fs::exists(dir + "/chessboard-data.txt")) GTEST_SKIP() << dir << " absent";
  rigcal::ImportOptions o;
  o.quiet = true;
  const Dataset d = WriteAndLoad(rigcal::ImportVisp(dir, o), "visp2");
  double nominal[9] = {0};
  ASSERT_TRUE(ReadVispIntrinsics(dir + "/franka_camera.xml", nominal));
  const Pose eMc = Pose::FromRotVec(Eigen::Vector3d(0.001783530191, 0.009173747947, 1.581782359),
                                    Eigen::Vector3d(0.05771519632, -0.03392488515, -0.04227690244));
  const Pose rMo = Pose::FromRotVec(Eigen::Vector3d(2.22636085, -2.213916548, 0.02071766945),
                                    Eigen::Vector3d(0.5364858483, 0.123945742, 0.09155742609));
  auto deg = [](const Pose& a, const Pose& b) { return rigcal::RotationErrorLeft(a.q, b.q).norm() * 180 / M_PI; };
  // cv::calibrateHandEye, every method, on solvePnP poses with ViSP's intrinsics.
  const cv::Mat K = (cv::Mat_<double>(3, 3) << nominal[0], 0, nominal[2], 0, nominal[1], nominal[3], 0, 0, 1);
  std::vector<cv::Mat> Rg, tg, Rc, tc;
  std::vector<Pose> T_ct;
  for (size_t i = 0; i < d.images.size(); ++i) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> pix;
    for (size_t j = 0; j < d.images[i].ids.size(); ++j) {
      const Eigen::Vector3d& X = d.target.points[d.images[i].ids[j]];
      obj.emplace_back(X.x(), X.y(), X.z());
      pix.emplace_back(d.images[i].uv[j].x(), d.images[i].uv[j].y());
    }
    cv::Mat rv, tv;
    ASSERT_TRUE(cv::solvePnP(obj, pix, K, cv::Mat(), rv, tv));
    cv::Mat R;
    cv::Rodrigues(rv, R);
    Rc.push_back(R);
    tc.push_back(tv);
    T_ct.push_back(Pose::FromRotVec(Eigen::Vector3d(rv.at<double>(0), rv.at<double>(1), rv.at<double>(2)),
                                    Eigen::Vector3d(tv.at<double>(0), tv.at<double>(1), tv.at<double>(2))));
    const Eigen::Matrix3d Re = d.robot[i].T_base_tool.q.toRotationMatrix();
    cv::Mat Rm(3, 3, CV_64F), tm(3, 1, CV_64F);
    for (int a = 0; a < 3; ++a) {
      tm.at<double>(a) = d.robot[i].T_base_tool.p[a];
      for (int b = 0; b < 3; ++b) Rm.at<double>(a, b) = Re(a, b);
    }
    Rg.push_back(Rm);
    tg.push_back(tm);
  }
  const std::pair<const char*, cv::HandEyeCalibrationMethod> methods[] = {
      {"Tsai", cv::CALIB_HAND_EYE_TSAI}, {"Park", cv::CALIB_HAND_EYE_PARK}, {"Horaud", cv::CALIB_HAND_EYE_HORAUD},
      {"Andreff", cv::CALIB_HAND_EYE_ANDREFF}, {"Daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
  for (const auto& [name, m] : methods) {
    cv::Mat R, t;
    cv::calibrateHandEye(Rg, tg, Rc, tc, R, t, m);
    Eigen::Matrix3d Re;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) Re(a, b) = R.at<double>(a, b);
    const Pose X(Eigen::Quaterniond(Re).normalized(), Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
    Eigen::Vector3d mean_p = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < T_ct.size(); ++i) mean_p += (d.robot[i].T_base_tool * X * T_ct[i]).p / T_ct.size();
    std::printf("cv::calibrateHandEye %-10s: - eMc %.3f mm %.4f deg; mean rMo - rMo %.3f mm\n", name,
                1e3 * (X.p - eMc.p).norm(), deg(eMc, X), 1e3 * (mean_p - rMo.p).norm());
    if (std::string(name) == "Park") {  // the conventions check
      EXPECT_LT((X.p - eMc.p).norm(), 1e-3);
      EXPECT_LT(deg(eMc, X), 0.1);
    }
  }
  for (bool fixed : {true, false}) {
    rigcal::StaticConfig c = VispHandEyeConfig(nominal, fixed);
    c.robot_poses_estimated = true;
    c.robot_rotation_rad = 1e-3;  // start values of the variance components
    c.robot_position_m = 1e-3;
    const rigcal::Result r = rigcal::SolveStatic(d, c);
    const Pose tcp = rigcal_test::PoseOf(r, "T_tool_cam"), btp = rigcal_test::PoseOf(r, "T_base_target");
    const YAML::Node rn = r.extra["noise"]["robot"];
    std::printf("robot poses estimated, intrinsics %s: T_tool_cam - eMc %.3f mm %.4f deg; T_base_target - rMo %.3f mm "
                "%.4f deg; noise: pixels %.4f px, robot %.4f deg %.3f mm (variance components)\n",
                fixed ? "fixed (ViSP's)" : "estimated", 1e3 * (tcp.p - eMc.p).norm(), deg(eMc, tcp),
                1e3 * (btp.p - rMo.p).norm(), deg(rMo, btp), r.extra["noise"]["corner_px"].as<double>(),
                rn["rotation_rad"].as<double>() * 180 / M_PI, 1e3 * rn["position_m"].as<double>());
    PrintPoseSigmas(r);
    if (fixed) {
      EXPECT_LT((tcp.p - eMc.p).norm(), 2e-3);
      EXPECT_LT(deg(eMc, tcp), 0.2);
      EXPECT_LT((btp.p - rMo.p).norm(), 3e-3);
      // The redundancies add up to rows - parameters.
      double red = 0;
      for (const auto& v : rn["redundancy"]) red += v.as<double>();
      EXPECT_NEAR(red, 2.0 * 432 + 6 * 8 - 60, 1e-6);
    } else {
      const char* names[4] = {"fx", "fy", "cx", "cy"};
      for (int k = 0; k < 4; ++k)
        std::printf("  camera.%s %.3f sigma %.3f (ViSP %.3f)\n", names[k], Get(r, std::string("camera.") + names[k]).value,
                    Sigma(r, std::string("camera.") + names[k]), nominal[k]);
      for (const char* n : {"k1", "k2", "p1", "p2"})
        std::printf("  camera.%s %.5f sigma %.5f\n", n, Get(r, std::string("camera.") + n).value,
                    Sigma(r, std::string("camera.") + n));
      EXPECT_EQ(Get(r, "camera.fx").status, "estimated");
    }
  }
}

}  // namespace
