// EuRoC's imu_april recording (../shared/data/euroc_imu_april): camera-IMU calibration without a robot
// (configs/camera_imu.yaml) against EuRoC's published T_BS = T_imu_cam0 and Basalt's calibration of the same
// sensor, the hardware-synchronised time offset (about 0), and a 7 ms shift of the camera stamps recovered.
// Skips when the data folder is absent.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "rigcal/core/lie.h"
#include "rigcal/import/import.h"
#include "rigcal/solver/joint_solver.h"
#include "../static/static_test_util.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
const std::string kSrc = std::string(RIGCAL_SHARED_DATA_DIR) + "/euroc_imu_april";
const std::string kConfig = std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_imu.yaml";

// EuRoC's cam0 intrinsics (the data's config.yaml; pinhole + radtan, k3 = 0), fx fy cx cy k1 k2 p1 p2 k3.
Eigen::VectorXd EurocIntrinsics() {
  Eigen::VectorXd v(9);
  v << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0;
  return v;
}

// EuRoC's T_BS (mav0/cam0/sensor.yaml) and Basalt's T_imu_cam0 (data/euroc_ds_calib.json), from the data's README.
Pose EurocTBS() {
  Eigen::Matrix3d R;
  R << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247, 0.025715529948,
      -0.0257744366974, 0.00375618835797, 0.999660727178;
  return Pose(Eigen::Quaterniond(R).normalized(), Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949));
}
Pose BasaltTImuCam() {
  return Pose(Eigen::Quaterniond(0.7123126, -0.0072398, 0.0075413, 0.7017845).normalized(),
              Eigen::Vector3d(-0.016775, -0.068939, 0.005139));
}

using rigcal_test::Sigma;
using rigcal_test::Value;

Pose ImuCam(const Result& r) { return rigcal_test::PoseOf(r, "T_cam_imu").Inverse(); }

// Distance of two poses: translation (m) and rotation angle (deg).
void Distance(const Pose& a, const Pose& b, double* dt_m, double* dr_deg) {
  *dt_m = (a.p - b.p).norm();
  *dr_deg = LogQ(Eigen::Quaterniond(a.q * b.q.conjugate())).norm() * 180.0 / M_PI;
}

struct SolveRun {
  Result result;
  double wall_s = 0;
};

// Without `noise_of`: the shipped configuration as it is (noise estimated by variance components). With it: the
// noise the variance components found in that run, held (variance_components off), so that the two solves weigh
// the residuals alike and their costs compare (and one solve, not several, is run).
SolveRun Solve(double camera_shift_s, bool fix_intrinsics, const Result* noise_of = nullptr) {
  ImportOptions o;
  o.quiet = true;
  o.camera_shift_s = camera_shift_s;
  const ImportOutput imp = ImportEurocApril(kSrc, o);
  JointConfig c = LoadJointConfig(kConfig);
  c.quiet = true;
  if (noise_of) {
    const YAML::Node g = noise_of->extra["variance_components"]["groups"];
    const NoiseSpec& n = imp.dataset.noise;
    c.estimate_variance = false;
    c.noise_overrides["corner_px"] = g["corners"]["estimated"].as<double>();
    c.noise_overrides["gyro_noise_density"] = n.gyro_noise_density * g["gyro"]["factor"].as<double>();
    c.noise_overrides["accel_noise_density"] = n.accel_noise_density * g["accel"]["factor"].as<double>();
  }
  if (fix_intrinsics) {
    // configs/camera_imu.yaml's default (dataset_intrinsics: fixed): the import carries EuRoC's intrinsics.
    EXPECT_EQ(c.dataset_intrinsics, "fixed");
    EXPECT_TRUE(imp.dataset.camera.nominal_intrinsics.has_value());
    if (imp.dataset.camera.nominal_intrinsics)
      EXPECT_LT((Eigen::VectorXd(imp.dataset.camera.nominal_intrinsics->values) - EurocIntrinsics()).norm(), 1e-9);
  } else {
    c.dataset_intrinsics = "ignore";  // the intrinsics estimated (Zhang's start)
  }
  const auto t0 = std::chrono::steady_clock::now();
  SolveRun run;
  run.result = SolveJoint(imp.dataset, c).result;
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

void Print(const char* label, const SolveRun& run) {
  const Result& r = run.result;
  const Pose T = ImuCam(r);
  double dt_e, dr_e, dt_b, dr_b;
  Distance(T, EurocTBS(), &dt_e, &dr_e);
  Distance(T, BasaltTImuCam(), &dt_b, &dr_b);
  std::printf("%s: T_imu_cam0 t = (%.2f %.2f %.2f) mm; to EuRoC's T_BS %.2f mm / %.3f deg, to Basalt's %.2f mm / "
              "%.3f deg; camera-IMU time offset %.4f +- %.4f ms; wall %.1f s for the 72 s recording\n",
              label, T.p.x() * 1e3, T.p.y() * 1e3, T.p.z() * 1e3, dt_e * 1e3, dr_e, dt_b * 1e3, dr_b,
              Value(r, "clock.camera_latency") * 1e3, Sigma(r, "clock.camera_latency") * 1e3, run.wall_s);
  for (const char* b : {"imu.gyro.bias.", "imu.accel.bias."}) {
    std::printf("  %s(x y z) = (", b);
    for (const char* a : {"x", "y", "z"})
      std::printf(" %.5g +- %.2g", Value(r, std::string(b) + a), Sigma(r, std::string(b) + a));
    std::printf(" ) %s\n", b[4] == 'g' ? "rad/s" : "m/s^2");
  }
  const auto it = r.residuals.find("camera");
  if (it != r.residuals.end())
    std::printf("  residual RMS: camera %.3f px, gyro %.2e rad/s, accel %.3f m/s^2 (normalised %.2f / %.2f / %.2f)\n",
                it->second.rms, r.residuals.at("gyro").rms, r.residuals.at("accel").rms, it->second.normalized_rms,
                r.residuals.at("gyro").normalized_rms, r.residuals.at("accel").normalized_rms);
}

class EurocImuApril : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kSrc + "/cam0_detections.csv")) GTEST_SKIP() << kSrc << " absent: EuRoC camera-IMU test skipped";
  }
};

TEST_F(EurocImuApril, ExtrinsicsAndTimeOffsetAgreeWithEurocsCalibrationAndAShiftIsRecovered) {
  const SolveRun base = Solve(0.0, true);
  Print("EuRoC imu_april, intrinsics fixed at EuRoC's", base);
  double dt, dr;
  Distance(ImuCam(base.result), EurocTBS(), &dt, &dr);
  EXPECT_LT(dt, 0.01) << "translation to EuRoC's T_BS, m";
  EXPECT_LT(dr, 0.5) << "rotation to EuRoC's T_BS, deg";
  const double offset = Value(base.result, "clock.camera_latency");
  EXPECT_LT(std::abs(offset), 1e-3) << "camera-IMU time offset, s";
  for (const char* n : {"imu.gyro.bias.x", "imu.accel.bias.x", "T_cam_imu.tx", "clock.camera_latency"})
    EXPECT_GT(Sigma(base.result, n), 0.0) << n;

  // 7 ms added to every camera stamp: the offset moves by 7 ms.
  const SolveRun shifted = Solve(0.007, true, &base.result);
  Print("EuRoC imu_april, camera stamps + 7 ms", shifted);
  const double recovered = Value(shifted.result, "clock.camera_latency") - offset;
  std::printf("  shift recovered: %.4f ms (added 7 ms)\n", recovered * 1e3);
  EXPECT_NEAR(recovered, 0.007, 5e-4);

  // The intrinsics estimated too: the differences to EuRoC's are reported. The problem with the intrinsics free
  // contains the one with them fixed, so its optimum cannot cost more (a check of convergence).
  const SolveRun free_run = Solve(0.0, false, &base.result);
  Print("EuRoC imu_april, intrinsics estimated", free_run);
  const Eigen::VectorXd ref = EurocIntrinsics();
  const char* names[] = {"camera.fx", "camera.fy", "camera.cx", "camera.cy", "camera.k1", "camera.k2", "camera.p1",
                         "camera.p2"};
  for (int i = 0; i < 8; ++i)
    std::printf("  %s = %.6g +- %.2g (EuRoC %.6g, difference %.3g)\n", names[i], Value(free_run.result, names[i]),
                Sigma(free_run.result, names[i]), ref[i], Value(free_run.result, names[i]) - ref[i]);
  // The base run's last solve was weighed with its `estimated` noise (configured x factor), which free_run holds.
  const double cost_fixed = base.result.solver["final_cost"].as<double>();
  const double cost_free = free_run.result.solver["final_cost"].as<double>();
  std::printf("  final cost: intrinsics fixed %.1f, estimated %.1f\n", cost_fixed, cost_free);
  EXPECT_LE(cost_free, cost_fixed * (1 + 1e-6));
  for (int i = 0; i < 8; ++i) EXPECT_GT(Sigma(free_run.result, names[i]), 0.0) << names[i];
}

}  // namespace
}  // namespace rigcal
