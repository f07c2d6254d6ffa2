// EuRoC's imu_april recording with both cameras and the IMU (../shared/data/euroc_imu_april: cam0, cam1, imu0) in
// one camera_imu solve, through the commands a user types: `rigcal import euroc-april SRC --camera cam0,cam1`, then
// `rigcal solve --config configs/camera_imu.yaml` as shipped. Against EuRoC's published calibration (the data's
// README): the stereo T_cam0_cam1, T_BS = T_imu_camk of each camera, and the hardware-synchronised time offsets
// (about 0). Then `rigcal export --format kalibr` on the result: a camchain-imucam with both cameras, read back.
// Skips when the data folder is absent.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "../io/rigcal_run.h"
#include "../static/static_test_util.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using testing_run::RunCapture;

const std::string kSrc = std::string(RIGCAL_SHARED_DATA_DIR) + "/euroc_imu_april";

Pose FromRows(const double m[12]) {
  Eigen::Matrix3d R;
  R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
  return Pose(Eigen::Quaterniond(R).normalized(), Eigen::Vector3d(m[3], m[7], m[11]));
}
// EuRoC's T_BS = T_imu_cam0 and T_imu_cam1 (mav0/camK/sensor.yaml, quoted in the data's README).
Pose EurocImuCam0() {
  const double m[12] = {0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
                        0.999557249008,  0.0149672133247, 0.025715529948,   -0.064676986768,
                        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949};
  return FromRows(m);
}
Pose EurocImuCam1() {
  const double m[12] = {0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
                        0.999598781151,  0.0130119051815, 0.0251588363115, 0.0453689425024,
                        -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038};
  return FromRows(m);
}

void Distance(const Pose& a, const Pose& b, double* dt_m, double* dr_deg) {
  *dt_m = (a.p - b.p).norm();
  *dr_deg = LogQ(Eigen::Quaterniond(a.q * b.q.conjugate())).norm() * 180.0 / M_PI;
}

Pose FromYamlMatrix(const YAML::Node& rows) {
  double m[12];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m[4 * r + c] = rows[r][c].as<double>();
  return FromRows(m);
}

TEST(EurocStereoImu, BothCamerasAndTheImuInOneShippedCameraImuSolveAgreeWithEurocsCalibration) {
  if (!fs::exists(kSrc + "/cam1_detections.csv")) GTEST_SKIP() << kSrc << " absent: EuRoC stereo-IMU test skipped";
  const fs::path tmp = fs::path(::testing::TempDir()) / "rigcal_euroc_stereo_imu";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const std::string bin = RIGCAL_BINARY, data = (tmp / "data").string(), out = (tmp / "out").string();
  int rc;
  std::string said = RunCapture(bin + " import euroc-april " + kSrc + " --camera cam0,cam1 --out " + data, &rc);
  ASSERT_EQ(rc, 0) << said;
  said = RunCapture(bin + " solve " + data + "/problem.yaml --config " + RIGCAL_SOURCE_DIR +
                        "/configs/camera_imu.yaml --out " + out,
                    &rc);
  ASSERT_EQ(rc, 0) << said;
  const Result r = ReadResult(out + "/result.yaml");
  const Pose T_imu_cam0 = rigcal_test::PoseOf(r, "T_cam_imu").Inverse();
  const Pose T_cam0_cam1 = rigcal_test::PoseOf(r, "T_cam0_cam1");
  const Pose T_imu_cam1 = T_imu_cam0 * T_cam0_cam1;
  double dt, dr;
  Distance(T_cam0_cam1, EurocImuCam0().Inverse() * EurocImuCam1(), &dt, &dr);
  std::printf("T_cam0_cam1: %.3f mm / %.4f deg from EuRoC's stereo calibration\n", dt * 1e3, dr);
  EXPECT_LT(dt, 1e-3);
  EXPECT_LT(dr, 0.1);
  Distance(T_imu_cam0, EurocImuCam0(), &dt, &dr);
  std::printf("T_imu_cam0: %.2f mm / %.3f deg from EuRoC's T_BS\n", dt * 1e3, dr);
  EXPECT_LT(dt, 0.01);
  EXPECT_LT(dr, 0.5);
  Distance(T_imu_cam1, EurocImuCam1(), &dt, &dr);
  std::printf("T_imu_cam1: %.2f mm / %.3f deg from EuRoC's T_BS\n", dt * 1e3, dr);
  EXPECT_LT(dt, 0.01);
  EXPECT_LT(dr, 0.5);
  for (const char* n : {"clock.camera_latency", "cam1.clock.camera_latency"}) {
    const Estimate* e = r.Find(n);
    ASSERT_NE(e, nullptr) << n;
    ASSERT_TRUE(e->sigma) << n;
    std::printf("%s: %.4f +- %.4f ms\n", n, e->value * 1e3, *e->sigma * 1e3);
    EXPECT_LT(std::abs(e->value), 1e-3) << n;
  }
  // Camera 1's intrinsics held at EuRoC's (dataset_intrinsics: fixed, the import's nominal ones).
  ASSERT_NE(r.Find("cam1.camera.fx"), nullptr);
  EXPECT_NEAR(r.Find("cam1.camera.fx")->value, 457.587, 1e-9);
  EXPECT_TRUE(fs::exists(out + "/residuals_cam1.csv"));
  ASSERT_TRUE(r.residuals.count("cam1.camera"));

  // Kalibr's camchain-imucam: both cameras with T_cam_imu, cam1's T_cn_cnm1 and timeshift, as the result says.
  const std::string chain = (tmp / "camchain.yaml").string();
  said = RunCapture(bin + " export " + out + "/result.yaml --format kalibr --out " + chain, &rc);
  ASSERT_EQ(rc, 0) << said;
  const YAML::Node y = YAML::LoadFile(chain);
  ASSERT_TRUE(y["cam0"] && y["cam1"]);
  Distance(FromYamlMatrix(y["cam0"]["T_cam_imu"]), T_imu_cam0.Inverse(), &dt, &dr);
  EXPECT_LT(dt, 1e-9);
  Distance(FromYamlMatrix(y["cam1"]["T_cam_imu"]), T_imu_cam1.Inverse(), &dt, &dr);
  EXPECT_LT(dt, 1e-9);
  EXPECT_LT(dr, 1e-6);
  Distance(FromYamlMatrix(y["cam1"]["T_cn_cnm1"]), T_cam0_cam1.Inverse(), &dt, &dr);
  EXPECT_LT(dt, 1e-9);
  EXPECT_LT(dr, 1e-6);
  EXPECT_NEAR(y["cam1"]["timeshift_cam_imu"].as<double>(), -r.Find("cam1.clock.camera_latency")->value, 1e-12);
  EXPECT_EQ(y["cam1"]["cam_overlaps"][0].as<int>(), 0);
  EXPECT_EQ(y["cam1"]["resolution"][0].as<int>(), 752);
}

}  // namespace
}  // namespace rigcal
