// Issue 13's consistency acceptance on real data, through the commands a user types with the shipped
// configuration: `rigcal import euroc-april ../shared/data/euroc_imu_april`, then `rigcal crossval PROBLEM --config
// configs/camera_imu.yaml --split halves`. Honest sigmas put every T_cam_imu entry, the time offset
// (clock.camera_latency) and the biases where the halves meet within 3 combined sigma of the halves' difference.
// Slow (two camera-IMU solves of 36 s each, 2-4 min); skipped when ../shared/data is not beside the checkout.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;

const std::string kSrc = std::string(RIGCAL_SHARED_DATA_DIR) + "/euroc_imu_april";

int RunCmd(const std::string& args) {
  const int rc = std::system((std::string(RIGCAL_BINARY) + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(EurocHalves, ShippedCameraImuSigmasHoldBetweenTheHalvesOfTheRecording) {
  if (!fs::exists(kSrc + "/cam0_detections.csv")) GTEST_SKIP() << kSrc << " absent";
  const fs::path dir = fs::path(testing::TempDir()) / "rigcal_euroc_halves";
  fs::remove_all(dir);
  const std::string data = (dir / "data").string(), out = (dir / "cv").string();
  ASSERT_EQ(RunCmd("import euroc-april " + kSrc + " --out " + data + " --quiet"), 0);
  ASSERT_EQ(RunCmd("crossval " + data + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                "/configs/camera_imu.yaml --split halves --out " + out + " --quiet"),
            0);
  const YAML::Node cv = YAML::LoadFile(out + "/crossval.yaml");
  int checked = 0;
  for (const YAML::Node& row : cv["table"]) {
    const std::string name = row["name"].as<std::string>();
    const double z = row["diff_over_sigma"].as<double>();
    std::printf("%-26s diff / combined sigma %+.2f\n", name.c_str(), z);
    const bool target = name.rfind("T_cam_imu.", 0) == 0 || name == "clock.camera_latency" ||
                        name.find(".bias_at_cut.") != std::string::npos;
    if (!target) continue;
    EXPECT_LE(std::abs(z), 3.0) << name;
    ++checked;
  }
  // Six T_cam_imu entries, the time offset, six biases where the halves meet.
  EXPECT_EQ(checked, 13);
  std::printf("%s\n", cv["summary"]["text"].as<std::string>().c_str());
}

}  // namespace
