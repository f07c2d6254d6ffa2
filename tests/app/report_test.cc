// `rigcal report` on a result folder shaped like a tiny solve's (result.yaml with covariance, residual statistics
// and observability, the dataset it names, and the optional residual / clock files) and on a comparison folder:
// the HTML renders, every image it references exists and decodes (cv::imread), missing inputs are listed, and bad
// input gives exit status 2 with nothing written.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "../io/test_dataset.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using testing_io::MakeSmallDataset;
using testing_io::MakeTempDir;
using testing_io::ReadText;
using testing_io::WriteText;

int RunRigcal(const std::string& args, std::string* out) {
  FILE* p = popen((std::string(RIGCAL_BINARY) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out->append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// A result like a joint solve's: intrinsics and a hand-eye block with a covariance, residuals, observability.
Result MakeSolveLikeResult(const std::string& dataset) {
  Result r;
  r.method = "joint";
  r.dataset = dataset;
  const std::vector<std::pair<std::string, double>> values = {
      {"camera.fx", 520.1}, {"camera.fy", 519.7}, {"camera.cx", 320.4}, {"camera.cy", 241.2},
      {"camera.k1", -0.12}, {"camera.k2", 0.08},  {"camera.p1", 4e-4},  {"camera.p2", -3e-4},
      {"camera.k3", -0.02}, {"T_tool_cam.tx", 0.021}, {"T_tool_cam.rz", 0.035}, {"clock.offset", -3.7}};
  const std::vector<double> sigmas = {0.05, 0.05, 0.06, 0.05, 1.6e-4, 4e-4, 1.4e-5, 1.8e-5, 2.7e-4, 4e-5, 2e-5, 1e-5};
  const int n = static_cast<int>(values.size());
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = g(rng);
  Eigen::MatrixXd corr = A * A.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd d = corr.diagonal().cwiseSqrt().cwiseInverse();
  corr = d.asDiagonal() * corr * d.asDiagonal();
  r.covariance.resize(n, n);
  for (int i = 0; i < n; ++i) {
    const std::string unit = values[i].first.rfind("camera.", 0) == 0 ? (i < 4 ? "px" : "1")
                             : values[i].first == "T_tool_cam.tx"   ? "m"
                             : values[i].first == "T_tool_cam.rz"   ? "rad"
                                                                    : "s";
    r.estimates.push_back({values[i].first, values[i].second, sigmas[i], unit, "estimated"});
    r.covariance_names.push_back(values[i].first);
    for (int j = 0; j < n; ++j) r.covariance(i, j) = corr(i, j) * sigmas[i] * sigmas[j];
  }
  r.estimates.push_back({"clock.drift", 0.0, {}, "1", "fixed"});
  r.residuals["camera"] = {1000, 0.3, 1.4, 2, "px", 1.0};
  r.residuals["gyro"] = {500, 0.0023, 0.01, 0, "rad/s", 0.95};
  r.residuals["accel"] = {500, 0.027, 0.13, 0, "m/s^2", 0.95};
  r.variance_factor = 0.998;
  r.solver = YAML::Load("{iterations: 9, termination: CONVERGENCE, times: {solve_s: 40.1, covariance_s: 2.8}}");
  r.extra = YAML::Load(
      "{observability: {eigenvalues_scaled: [0.0003, 0.002, 0.05, 0.4, 0.9, 1.0, 1.1, 1.3, 2.0, 2.5, 3.1, 4.2],"
      " eigenvalues_note: correlation form,"
      " weakest_directions: [{eigenvalue: 0.0003, direction: [{name: camera.k1, weight: 0.6},"
      " {name: camera.k3, weight: -0.5}]}], unobservable: []}}");
  return r;
}

void WriteOptionalInputs(const std::string& dir) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  std::string cam = "stamp_ns,corner_id,u,v,du,dv\n";
  for (int img = 0; img < 20; ++img)
    for (int id = 0; id < 20; ++id)
      cam += std::to_string(1'000'000'000LL + img * 100'000'000LL) + "," + std::to_string(id) + "," +
             std::to_string(40.0 + 28.0 * id) + "," + std::to_string(30.0 + 21.0 * img) + "," +
             std::to_string(0.3 * g(rng)) + "," + std::to_string(0.3 * g(rng)) + "\n";
  WriteText(dir + "/residuals_camera.csv", cam);
  std::string imu =
      "stamp_ns,gyro_meas_x,gyro_meas_y,gyro_meas_z,gyro_pred_x,gyro_pred_y,gyro_pred_z,"
      "accel_meas_x,accel_meas_y,accel_meas_z,accel_pred_x,accel_pred_y,accel_pred_z\n";
  for (int i = 0; i < 400; ++i) {
    const double t = i * 0.005;
    imu += std::to_string(2'000'000'000LL + i * 5'000'000LL);
    double w[3], a[3];
    for (int k = 0; k < 3; ++k) w[k] = 0.5 * std::sin(2 * M_PI * 0.25 * t + k), a[k] = (k == 2 ? 9.81 : 0.0) + 0.1 * w[k];
    for (int k = 0; k < 3; ++k) imu += "," + std::to_string(w[k] + 0.0024 * g(rng));
    for (int k = 0; k < 3; ++k) imu += "," + std::to_string(w[k]);
    for (int k = 0; k < 3; ++k) imu += "," + std::to_string(a[k] + 0.028 * g(rng));
    for (int k = 0; k < 3; ++k) imu += "," + std::to_string(a[k]);
    imu += "\n";
  }
  WriteText(dir + "/residuals_imu.csv", imu);
  std::string clk = "offset_s,correlation\n";
  for (int i = -600; i <= 600; ++i) {
    const double o = i * 0.1;
    clk += std::to_string(o) + "," + std::to_string(std::exp(-std::pow(o + 3.7, 2)) * 0.99 + 0.1 * std::cos(o)) + "\n";
  }
  WriteText(dir + "/clock_correlation.csv", clk);
  std::string robot = "stamp_ns,dp_x,dp_y,dp_z,dr_x,dr_y,dr_z\n";
  for (int i = 0; i < 500; ++i) {
    robot += std::to_string(i * 10'000'000LL);
    for (int k = 0; k < 6; ++k) robot += "," + std::to_string(1e-4 * g(rng));
    robot += "\n";
  }
  WriteText(dir + "/residuals_robot.csv", robot);
}

// The images report.html references; each must exist and decode.
std::set<std::string> CheckImages(const std::string& dir) {
  const std::string html = ReadText(dir + "/report.html");
  EXPECT_NE(html.find("</html>"), std::string::npos);
  std::set<std::string> names;
  const std::regex img(R"re(<img src="report/([^"]+)")re");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), img); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1];
    names.insert(name);
    const cv::Mat m = cv::imread(dir + "/report/" + name);
    EXPECT_FALSE(m.empty()) << name << " does not decode";
    EXPECT_GT(m.cols, 100) << name;
    EXPECT_GT(m.rows, 100) << name;
  }
  return names;
}

std::string MakeResultDir(bool optional_inputs) {
  const std::string dir = MakeTempDir();
  fs::create_directories(dir + "/problem");
  WriteDataset(MakeSmallDataset(), dir + "/problem");
  WriteResult(MakeSolveLikeResult(dir + "/problem/problem.yaml"), dir + "/result.yaml");
  if (optional_inputs) WriteOptionalInputs(dir);
  return dir;
}

TEST(Report, SolveFolderWithAllInputsRendersEveryPlotAndEveryImageDecodes) {
  const std::string dir = MakeResultDir(true);
  std::string out;
  ASSERT_EQ(RunRigcal("report " + dir, &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir);
  for (const char* expected :
       {"correlation.png", "observability_eigenvalues.png", "projection_uncertainty.png", "reprojection_scatter.png",
        "reprojection_residuals.png", "reprojection_rms_per_image.png", "hist_camera.png", "imu_gyro.png",
        "imu_accel.png", "hist_gyro.png", "hist_accel.png", "clock_correlation.png", "clock_alignment.png"})
    EXPECT_TRUE(images.count(expected)) << expected << " missing; report said:\n" << out;
  const std::string html = ReadText(dir + "/report.html");
  EXPECT_NE(html.find("camera.fx"), std::string::npos);  // the parameter table
  EXPECT_NE(html.find("camera.k1 +0.600"), std::string::npos);  // the weakest direction
  EXPECT_EQ(html.find("Plots not drawn"), std::string::npos);
  // A second run replaces the report as a whole.
  ASSERT_EQ(RunRigcal("report " + dir, &out), 0) << out;
  EXPECT_EQ(CheckImages(dir), images);
}

// The real pipeline: simulate the tiny seed experiment, solve it, report: every plot of the issue is drawn from
// the files solve writes, and every image decodes.
TEST(Report, ReportOfARealSolveDrawsEveryPlot) {
  const std::string dir = MakeTempDir();
  const std::string cfg = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";
  std::string out;
  ASSERT_EQ(RunRigcal("simulate " + cfg + " --out " + dir + "/data --quiet", &out), 0) << out;
  ASSERT_EQ(RunRigcal("solve " + dir + "/data/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/joint.yaml --out " + dir + "/joint --quiet",
                      &out),
            0)
      << out;
  ASSERT_EQ(RunRigcal("report " + dir + "/joint", &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir + "/joint");
  for (const char* expected :
       {"correlation.png", "observability_eigenvalues.png", "projection_uncertainty.png", "reprojection_scatter.png",
        "reprojection_rms_per_image.png", "hist_camera.png", "imu_gyro.png", "imu_accel.png", "hist_gyro.png",
        "hist_accel.png", "hist_robot_position.png", "hist_robot_rotation.png", "clock_correlation.png",
        "clock_alignment.png"})
    EXPECT_TRUE(images.count(expected)) << expected << " missing; report said:\n" << out;
  EXPECT_EQ(ReadText(dir + "/joint/report.html").find("Plots not drawn"), std::string::npos);
  fs::remove_all(dir);
}

// A tiny simulation whose IMU biases walk, solved with the shipped configs/joint.yaml: solve writes imu_bias.csv
// and result.yaml's variance_components:, and the report draws the bias paths and the noise table.
TEST(Report, ReportOfASolveWithBiasWalksDrawsTheBiasPaths) {
  const std::string dir = MakeTempDir();
  std::string cfg = ReadText(std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml");
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"gyro_bias_random_walk: 0.0", "2.0e-4"},
                                   std::pair<std::string, std::string>{"accel_bias_random_walk: 0.0", "3.0e-3"}}) {
    const size_t at = cfg.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    cfg.replace(at, key.size(), key.substr(0, key.find(':') + 2) + value);
  }
  WriteText(dir + "/walk.yaml", cfg);
  std::string out;
  ASSERT_EQ(RunRigcal("simulate " + dir + "/walk.yaml --out " + dir + "/data --quiet", &out), 0) << out;
  ASSERT_EQ(RunRigcal("solve " + dir + "/data/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/joint.yaml --out " + dir + "/joint --quiet",
                      &out),
            0)
      << out;
  ASSERT_TRUE(fs::exists(dir + "/joint/imu_bias.csv"));
  ASSERT_EQ(RunRigcal("report " + dir + "/joint", &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir + "/joint");
  for (const char* expected : {"imu_bias_gyro.png", "imu_bias_accel.png", "hist_gyro.png"})
    EXPECT_TRUE(images.count(expected)) << expected << " missing; report said:\n" << out;
  const std::string html = ReadText(dir + "/joint/report.html");
  EXPECT_NE(html.find("Noise estimated from the data"), std::string::npos);
  EXPECT_NE(html.find("random_walk"), std::string::npos);
  EXPECT_EQ(html.find("Plots not drawn"), std::string::npos);
  fs::remove_all(dir);
}

// camera_only on Bouguet's real corners with the shipped configuration: solve writes residuals_camera.csv and the
// report draws the camera plots from it (residuals over the image, the residual vectors, the per-image RMS with the
// worst images named, the normalised histogram), every image decoding.
TEST(Report, CameraOnlySolveOfBouguetsCornersDrawsTheResidualPlots) {
  const std::string src = std::string(RIGCAL_SHARED_DATA_DIR) + "/bouguet_calib_example";
  if (!fs::exists(src + "/corners.csv")) GTEST_SKIP() << src << " absent (../shared/data not beside the checkout)";
  const std::string dir = MakeTempDir();
  std::string out;
  ASSERT_EQ(RunRigcal("import bouguet " + src + " --quiet --out " + dir + "/data", &out), 0) << out;
  ASSERT_EQ(RunRigcal("solve " + dir + "/data/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/camera_only.yaml --out " + dir + "/cam --quiet",
                      &out),
            0)
      << out;
  ASSERT_TRUE(fs::exists(dir + "/cam/residuals_camera.csv"));
  ASSERT_EQ(RunRigcal("report " + dir + "/cam", &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir + "/cam");
  for (const char* expected : {"reprojection_scatter.png", "reprojection_residuals.png", "reprojection_rms_per_image.png",
                               "hist_camera.png", "projection_uncertainty.png", "correlation.png"})
    EXPECT_TRUE(images.count(expected)) << expected << " missing; report said:\n" << out;
  const std::string html = ReadText(dir + "/cam/report.html");
  EXPECT_NE(html.find("The worst images"), std::string::npos);
  EXPECT_NE(html.find("corner(s) rejected as outliers"), std::string::npos);  // Bouguet's clicked corners: 25
  EXPECT_NE(html.find("Lens model chosen by the data: <b>k3 held at 0</b>"), std::string::npos);
  // The shipped target_warp: auto finds Bouguet's board bent by 0.23 mm (README, Board warp).
  EXPECT_NE(html.find("Board warp chosen by the data: <b>warped"), std::string::npos);
  EXPECT_NE(html.find("+0.234 / +0.027 mm"), std::string::npos);
  EXPECT_NE(html.find("Outlier rejection on: "), std::string::npos);
  // The report has the modes of the user's other outputs (0666 / 0777 less the umask), not mkstemp's private 0600.
  const mode_t mask = umask(0);
  umask(mask);
  const auto mode = [](const std::string& p) { return static_cast<unsigned>(fs::status(p).permissions()) & 0777u; };
  EXPECT_EQ(mode(dir + "/cam/report.html"), 0666u & ~static_cast<unsigned>(mask));
  EXPECT_EQ(mode(dir + "/cam/report"), 0777u & ~static_cast<unsigned>(mask));
  EXPECT_EQ(mode(dir + "/cam/report/hist_camera.png"), 0666u & ~static_cast<unsigned>(mask));
  fs::remove_all(dir);
}

// pose_pairs on MoveIt's 50 real eye-to-hand pairs (solve without --config): solve writes
// residuals_target_pose.csv and the report draws the pose residuals over time and their histograms.
TEST(Report, PosePairsSolveOfMoveItsPairsDrawsThePoseResidualPlots) {
  const std::string src = std::string(RIGCAL_SHARED_DATA_DIR) + "/moveit_eye_to_hand";
  if (!fs::exists(src)) GTEST_SKIP() << src << " absent (../shared/data not beside the checkout)";
  const std::string dir = MakeTempDir();
  std::string out;
  ASSERT_EQ(RunRigcal("import moveit " + src + " --rig eye_to_hand --quiet --out " + dir + "/data", &out), 0) << out;
  ASSERT_EQ(RunRigcal("solve " + dir + "/data/problem.yaml --out " + dir + "/pairs --quiet", &out), 0) << out;
  const std::string csv = ReadText(dir + "/pairs/residuals_target_pose.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "stamp_ns,dr_x,dr_y,dr_z,dp_x,dp_y,dp_z");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 51);  // header + 50 pairs
  ASSERT_EQ(RunRigcal("report " + dir + "/pairs", &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir + "/pairs");
  for (const char* expected :
       {"target_pose_residuals.png", "hist_target_pose_rotation.png", "hist_target_pose_position.png"})
    EXPECT_TRUE(images.count(expected)) << expected << " missing; report said:\n" << out;
  fs::remove_all(dir);
}

TEST(Report, MissingResidualFilesAreListedAndTheirPlotsSkipped) {
  const std::string dir = MakeResultDir(false);
  std::string out;
  ASSERT_EQ(RunRigcal("report " + dir, &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir);
  EXPECT_TRUE(images.count("correlation.png"));
  EXPECT_FALSE(images.count("reprojection_scatter.png"));
  const std::string html = ReadText(dir + "/report.html");
  for (const char* f : {"residuals_camera.csv", "residuals_imu.csv", "clock_correlation.csv"})
    EXPECT_NE(html.find(f), std::string::npos) << f;
}

TEST(Report, ComparisonFolderPlotsErrorsWithErrorBars) {
  const std::string dir = MakeTempDir();
  WriteText(dir + "/comparison.md", "# Comparison: joint vs stepwise\n");
  WriteText(dir + "/comparison.csv",
            "name,unit,truth,a,a_sigma,b,b_sigma,a_error,b_error,a_error_in_sigmas\n"
            "camera.fx,px,650,649.9,0.047,649.4,5.3,-0.1,-0.6,2.1\n"
            "camera.cx,px,641.3,641.31,0.06,642.4,1.1,0.01,1.1,0.2\n"
            "T_tool_cam.tx,m,0.021,0.02102,3.9e-05,0.02276,8.4e-05,2e-05,0.00176,0.6\n"
            "T_tool_cam.rx,rad,0.021,0.021006,6.6e-05,0.01713,,6e-06,-0.0038,0.1\n"
            "clock.offset,s,-3.7,-3.700006,1e-05,-3.67,0.03,-6e-06,0.03,0.6\n");
  std::string out;
  ASSERT_EQ(RunRigcal("report " + dir, &out), 0) << out;
  const std::set<std::string> images = CheckImages(dir);
  EXPECT_TRUE(images.count("comparison_camera_px.png")) << out;
  EXPECT_TRUE(images.count("comparison_T_tool_cam_mm.png")) << out;
  EXPECT_TRUE(images.count("comparison_T_tool_cam_deg.png")) << out;
  EXPECT_TRUE(images.count("comparison_clock_ms.png")) << out;
  EXPECT_NE(ReadText(dir + "/report.html").find("joint vs stepwise"), std::string::npos);
}

TEST(Report, BadInputGivesExitTwoAndWritesNothing) {
  const std::string dir = MakeTempDir();
  std::string out;
  EXPECT_EQ(RunRigcal("report " + dir, &out), 2) << out;  // neither result.yaml nor comparison.csv
  WriteText(dir + "/result.yaml", "format: something-else\n");
  out.clear();
  EXPECT_EQ(RunRigcal("report " + dir, &out), 2) << out;
  EXPECT_NE(out.find("result.yaml"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/report.html"));
  EXPECT_FALSE(fs::exists(dir + "/report"));
  for (const auto& e : fs::directory_iterator(dir))  // no staging folder left behind
    EXPECT_EQ(e.path().filename().string().rfind(".report", 0), std::string::npos) << e.path();
  EXPECT_EQ(RunRigcal("report " + dir + "/no_such_folder", &out), 2);
}

}  // namespace
}  // namespace rigcal
