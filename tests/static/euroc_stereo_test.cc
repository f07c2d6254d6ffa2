// EuRoC imu_april's stereo pair (../shared/data/euroc_imu_april, cam0 + cam1; skipped when absent), as a user runs
// it: `rigcal import euroc-april SRC --camera cam0,cam1`, then `rigcal solve problem.yaml --config
// configs/camera_only.yaml` (the shipped configuration).
//  - Side by side with an independent tool: on every 10th instant both cameras see (their common corners),
//    rigcal's camera_only with OpenCV's model and estimator (k3 held, every corner, one pixel noise for both
//    cameras) and cv::stereoCalibrate (intrinsics from cv::calibrateCamera, refined) must reach the same optimum.
//  - The whole recording with the shipped configuration, against EuRoC's published stereo calibration
//    (config.yaml T_cam0_cam1, in the importer's euroc_reference.yaml), to issue 15's 1 mm / 0.1 deg. The shipped
//    target_points: auto refines the AprilGrid's points (its tags are about 1 mm smaller than the nominal 88 mm):
//    0.84 mm / 0.040 deg; with the points as given 1.34 mm / 0.044 deg (README, Refined target points).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <set>

#include "rigcal/core/lie.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "static_test_util.h"

namespace {

using rigcal_test::Sigma;
using rigcal_test::Value;

Eigen::Matrix4d Matrix(const YAML::Node& rows) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = rows[r][c].as<double>();
  return T;
}

// How far T_cam0_cam1 is from EuRoC's T_ref: |dt| (mm) and the angle of the rotation between them (deg).
std::pair<double, double> OffReference(const rigcal::Pose& T, const Eigen::Matrix4d& T_ref) {
  const Eigen::Quaterniond q_ref(Eigen::Matrix3d(T_ref.topLeftCorner<3, 3>()));
  return {(T.p - T_ref.topRightCorner<3, 1>()).norm() * 1e3,
          rigcal::LogQ(Eigen::Quaterniond(q_ref.conjugate() * T.q)).norm() * 180 / M_PI};
}

// OpenCV's stereo pose (p_cam1 = R p_cam0 + T) as T_cam0_cam1.
rigcal::Pose FromOpenCvStereo(const cv::Mat& R, const cv::Mat& T) {
  Eigen::Matrix3d Rm;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    t[i] = T.at<double>(i);
    for (int j = 0; j < 3; ++j) Rm(i, j) = R.at<double>(i, j);
  }
  return rigcal::Pose(Eigen::Quaterniond(Rm), t).Inverse();
}

// The import of both cameras (once per test program), in a folder of the test's own: ctest runs each test as its
// own process, two of them at once with -j2, and one folder shared by both was removed under the other.
std::string ImportedStereo() {
  static std::string problem;
  if (!problem.empty()) return problem;
  const std::string src = rigcal_test::SharedData("euroc_imu_april");
  const std::string data = rigcal_test::FreshDir(std::string("euroc_stereo_import_") +
                                                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
  if (rigcal_test::RunRigcal("import euroc-april " + src + " --camera cam0,cam1 --quiet --out " + data) == 0)
    problem = data + "/problem.yaml";
  return problem;
}

TEST(EurocStereo, CameraOnlyWithBothCamerasGivesEurocsStereoPose) {
  const std::string src = rigcal_test::SharedData("euroc_imu_april");
  if (!std::filesystem::exists(src + "/cam1_detections.csv")) GTEST_SKIP() << src << "/cam1_detections.csv absent";
  const std::string problem = ImportedStereo();
  ASSERT_FALSE(problem.empty());
  const std::string data = std::filesystem::path(problem).parent_path().string();
  const rigcal::Dataset d = rigcal::LoadDataset(problem);
  ASSERT_EQ(d.camera_count(), 2);
  long corners1 = 0;
  for (const auto& im : d.images_of(1)) corners1 += static_cast<long>(im.ids.size());
  EXPECT_EQ(corners1, 178764);  // the folder README's count for cam1
  EXPECT_EQ(d.images_of(1).size(), 1416u);
  ASSERT_TRUE(d.camera_spec(1).nominal_intrinsics.has_value());
  EXPECT_EQ(d.camera_spec(1).nominal_intrinsics->values[0], 457.587);  // config.yaml cam1 proj_params
  const YAML::Node ref = YAML::LoadFile(data + "/euroc_reference.yaml");
  const Eigen::Matrix4d T_ref = Matrix(ref["reference_T_cam0_cam1"]);
  const Eigen::Matrix4d T_imu_cam0 = Matrix(ref["reference_T_imu_cam0"]);
  const Eigen::Matrix4d T_imu_cam1 = Matrix(ref["reference_T_imu_cam1"]);
  EXPECT_LT((T_imu_cam0.inverse() * T_imu_cam1 - T_ref).cwiseAbs().maxCoeff(), 2e-6);

  const std::string out = rigcal_test::FreshDir("euroc_stereo_out");
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                                   "/configs/camera_only.yaml --out " + out),
            0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  const rigcal::Pose T = rigcal_test::PoseOf(r, "T_cam0_cam1");
  const auto [dt_mm, dr_deg] = OffReference(T, T_ref);
  std::printf("T_cam0_cam1: t = (%.5f %.5f %.5f) m, EuRoC (%.5f %.5f %.5f) m: |dt| %.3f mm; rotation %.4f deg off\n",
              T.p.x(), T.p.y(), T.p.z(), T_ref(0, 3), T_ref(1, 3), T_ref(2, 3), dt_mm, dr_deg);
  std::printf("sigmas: tx %.4f ty %.4f tz %.4f mm, rx %.4f ry %.4f rz %.4f deg; cam0 fx %.3f +- %.3f, cam1 fx %.3f "
              "+- %.3f px (EuRoC 458.654, 457.587)\n",
              Sigma(r, "T_cam0_cam1.tx") * 1e3, Sigma(r, "T_cam0_cam1.ty") * 1e3, Sigma(r, "T_cam0_cam1.tz") * 1e3,
              Sigma(r, "T_cam0_cam1.rx") * 180 / M_PI, Sigma(r, "T_cam0_cam1.ry") * 180 / M_PI,
              Sigma(r, "T_cam0_cam1.rz") * 180 / M_PI, Value(r, "camera.fx"), Sigma(r, "camera.fx"),
              Value(r, "cam1.camera.fx"), Sigma(r, "cam1.camera.fx"));
  EXPECT_LT(dt_mm, 1.0);   // issue 15's bounds
  EXPECT_LT(dr_deg, 0.1);
  const YAML::Node tr = r.extra["target_refinement"];
  ASSERT_TRUE(tr) << "the shipped configuration no longer refines the target's points";
  ASSERT_EQ(tr["chosen"].as<std::string>().rfind("refined", 0), 0u) << tr["chosen"].as<std::string>();
  std::printf("target points: %d refined, offsets RMS %.3f mm, max %.3f mm (sigma %.4f mm); BIC nominal - refined "
              "%.1f\n", tr["points_refined"].as<int>(), tr["offset_rms_m"].as<double>() * 1e3,
              tr["offset_max_m"].as<double>() * 1e3, tr["offset_sigma_mean_m"].as<double>() * 1e3,
              tr["bic_nominal_minus_refined"].as<double>());
  EXPECT_EQ(tr["points_refined"].as<int>(), 144);
  EXPECT_GT(tr["bic_nominal_minus_refined"].as<double>(), 0.0);
  // Each camera's corners: RMS 0.31 px with the points as given; the board's own errors were a third of it.
  for (int cam = 0; cam < 2; ++cam) EXPECT_LT(r.extra["cameras"][cam]["rms_px"].as<double>(), 0.25) << cam;
  EXPECT_TRUE(std::filesystem::exists(out + "/target_points_refined.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/target_point_offsets.csv"));
  const YAML::Node ws = r.extra["warp_selection"];
  ASSERT_TRUE(ws) << "the shipped configuration no longer selects a board warp";
  std::printf("target: %s, BIC flat - warped %.1f\n", ws["chosen"].as<std::string>().c_str(),
              ws["bic_flat_minus_warped"].as<double>());
  for (const char* n : {"T_cam0_cam1.tx", "T_cam0_cam1.rz", "camera.fx", "cam1.camera.fx"}) EXPECT_GT(Sigma(r, n), 0.0) << n;
  // The corner errors of this recording are correlated between images beyond their white noise: the shipped
  // time-correlation check widens the sigmas (with the points as given and 4 lags: tz's by 4.2x, ry's by 6.3x, fx's
  // by 24x; refined, much of the correlation was the board's own errors: 2.3x, 2.9x, 4.1x).
  const YAML::Node tc = r.extra["time_correlation"];
  ASSERT_TRUE(tc && tc["sigma_factors_with_correlated"]) << "no time_correlation node";
  const YAML::Node f = tc["sigma_factors_with_correlated"];
  for (const char* n : {"T_cam0_cam1.tz", "T_cam0_cam1.ry", "camera.fx", "cam1.camera.fx"}) {
    ASSERT_TRUE(f[n]) << n << " not widened";
    std::printf("  %-16s sigma widened x%.2f\n", n, f[n].as<double>());
    EXPECT_GT(f[n].as<double>(), 2.0) << n;
  }
  const double dz = T_ref(2, 3) - T.p.z();
  std::printf("EuRoC's tz - rigcal's: %+.3f mm = %.1f sigma (%.1f of the model's)\n", dz * 1e3,
              dz / Sigma(r, "T_cam0_cam1.tz"), dz / Sigma(r, "T_cam0_cam1.tz") * f["T_cam0_cam1.tz"].as<double>());
}

TEST(EurocStereo, SameOptimumAsOpenCvsStereoCalibrateOnTheSameCorners) {
  const std::string src = rigcal_test::SharedData("euroc_imu_april");
  if (!std::filesystem::exists(src + "/cam1_detections.csv")) GTEST_SKIP() << src << "/cam1_detections.csv absent";
  const std::string problem = ImportedStereo();
  ASSERT_FALSE(problem.empty());
  const rigcal::Dataset d = rigcal::LoadDataset(problem);
  // Every 10th instant both cameras see, each with the corners both see.
  std::map<int64_t, const rigcal::ImageObs*> at1;
  for (const auto& im : d.images_of(1)) at1[im.stamp_ns] = &im;
  rigcal::Dataset sub = d;
  sub.images.clear();
  sub.more_cameras[0].images.clear();
  sub.imu.clear();
  sub.imu_file.clear();
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> ip[2];
  int shared = 0;
  for (const auto& im0 : d.images) {
    const auto it = at1.find(im0.stamp_ns);
    if (it == at1.end() || shared++ % 10 != 0) continue;
    const rigcal::ImageObs& im1 = *it->second;
    std::map<int, Eigen::Vector2d> uv1;
    for (size_t j = 0; j < im1.ids.size(); ++j) uv1[im1.ids[j]] = im1.uv[j];
    rigcal::ImageObs a, b;
    a.stamp_ns = b.stamp_ns = im0.stamp_ns;
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p0, p1;
    for (size_t j = 0; j < im0.ids.size(); ++j) {
      const auto u1 = uv1.find(im0.ids[j]);
      if (u1 == uv1.end()) continue;
      a.ids.push_back(im0.ids[j]);
      a.uv.push_back(im0.uv[j]);
      b.ids.push_back(im0.ids[j]);
      b.uv.push_back(u1->second);
      const Eigen::Vector3d& X = d.target.points[im0.ids[j]];
      o.emplace_back(X.x(), X.y(), X.z());
      p0.emplace_back(im0.uv[j].x(), im0.uv[j].y());
      p1.emplace_back(u1->second.x(), u1->second.y());
    }
    if (o.size() < 20) continue;
    sub.images.push_back(a);
    sub.more_cameras[0].images.push_back(b);
    obj.push_back(o);
    ip[0].push_back(p0);
    ip[1].push_back(p1);
  }
  ASSERT_GT(obj.size(), 100u);
  const std::string dir = rigcal_test::FreshDir("euroc_stereo_sub");
  std::filesystem::create_directories(dir);
  rigcal::WriteDataset(sub, dir);
  // OpenCV's model and estimator: radtan with k3 held, every corner, equal weights (one configured pixel noise).
  const rigcal::Result r = rigcal_test::SolveCameraOnlyAsOpenCv(dir + "/problem.yaml", "[k3]", "euroc_stereo_sub_out");

  const cv::Size size(d.camera.width, d.camera.height);
  cv::Mat K[2], D[2];
  for (int c = 0; c < 2; ++c) {
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(obj, ip[c], size, K[c], D[c], rv, tv, cv::CALIB_FIX_K3);
  }
  cv::Mat R, T, E, F;
  const double rms = cv::stereoCalibrate(obj, ip[0], ip[1], K[0], D[0], K[1], D[1], size, R, T, E, F,
                                         cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
                                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 300, 1e-15));
  // rigcal's T_cam0_cam1 inverted is OpenCV's R, T (p_cam1 = R p_cam0 + T).
  const rigcal::Pose T01 = rigcal_test::PoseOf(r, "T_cam0_cam1");
  const rigcal::Pose T10 = T01.Inverse();
  double dt = 0, dr = 0;
  for (int i = 0; i < 3; ++i) {
    dt = std::max(dt, std::abs(T10.p[i] - T.at<double>(i)));
    for (int j = 0; j < 3; ++j) dr = std::max(dr, std::abs(T10.R()(i, j) - R.at<double>(i, j)));
  }
  std::printf("%zu instants, stereoCalibrate RMS %.4f px: rigcal vs OpenCV T %.2e m, R %.2e\n", obj.size(), rms, dt, dr);
  const char* names[9] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  for (int c = 0; c < 2; ++c) {
    const double cv_values[9] = {K[c].at<double>(0, 0), K[c].at<double>(1, 1), K[c].at<double>(0, 2),
                                 K[c].at<double>(1, 2), D[c].at<double>(0),    D[c].at<double>(1),
                                 D[c].at<double>(2),    D[c].at<double>(3),    D[c].at<double>(4)};
    for (int k = 0; k < 9; ++k) {
      const std::string n = rigcal::CameraPrefix(c) + "camera." + names[k];
      std::printf("  %-16s rigcal %.6f  OpenCV %.6f  sigma %.2e\n", n.c_str(), Value(r, n), cv_values[k],
                  Sigma(r, n) > 0 ? Sigma(r, n) : 0.0);
      // float32 points in OpenCV: agreement to a few hundredths of a sigma (sigma ~0.2 px, ~1e-3 for k1).
      if (k < 4) EXPECT_NEAR(Value(r, n), cv_values[k], 2e-3) << n;
      else EXPECT_NEAR(Value(r, n), cv_values[k], 2e-5) << n;
    }
  }
  EXPECT_LT(dt, 2e-6);  // m
  EXPECT_LT(dr, 2e-6);

  // The same OpenCV stereo calibration against EuRoC's published T_cam0_cam1: with the intrinsics estimated from
  // these corners (as any camera-only calibration must) and with EuRoC's own intrinsics held (from its calibration
  // sequence). Session 14, on this subsample: 0.47 mm / 0.31 deg estimated, 0.36 mm / 0.032 deg held; over the ten
  // disjoint subsamples (every 10th instant from offsets 0..9) 0.47-1.55 mm / 0.14-0.34 deg estimated and
  // 0.34-0.38 mm / 0.029-0.033 deg held. So the recording's corners reproduce EuRoC's stereo pose only through
  // EuRoC's intrinsics (README, Several cameras).
  const YAML::Node ref = YAML::LoadFile(std::filesystem::path(problem).parent_path().string() + "/euroc_reference.yaml");
  const Eigen::Matrix4d T_ref = Matrix(ref["reference_T_cam0_cam1"]);
  const auto [free_mm, free_deg] = OffReference(FromOpenCvStereo(R, T), T_ref);
  cv::Mat Kn[2], Dn[2];
  for (int c = 0; c < 2; ++c) {
    ASSERT_TRUE(d.camera_spec(c).nominal_intrinsics.has_value()) << "camera " << c;
    const Eigen::VectorXd v = Eigen::VectorXd(d.camera_spec(c).nominal_intrinsics->values);
    Kn[c] = (cv::Mat_<double>(3, 3) << v[0], 0, v[2], 0, v[1], v[3], 0, 0, 1);
    Dn[c] = (cv::Mat_<double>(1, 5) << v[4], v[5], v[6], v[7], v[8]);
  }
  cv::Mat Rh, Th;
  cv::stereoCalibrate(obj, ip[0], ip[1], Kn[0], Dn[0], Kn[1], Dn[1], size, Rh, Th, E, F, cv::CALIB_FIX_INTRINSIC,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 300, 1e-15));
  const auto [held_mm, held_deg] = OffReference(FromOpenCvStereo(Rh, Th), T_ref);
  std::printf("OpenCV vs EuRoC's T_cam0_cam1: intrinsics estimated %.3f mm / %.4f deg, EuRoC's held %.3f mm / %.4f "
              "deg\n", free_mm, free_deg, held_mm, held_deg);
  // Held: the import's conventions and EuRoC's reference agree (issue 15's bound, 1 mm / 0.1 deg).
  EXPECT_LT(held_mm, 1.0);
  EXPECT_LT(held_deg, 0.1);
}

}  // namespace
