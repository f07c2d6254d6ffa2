// A small synthetic dataset for the io tests, written into a fresh temporary folder.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "rigcal/core/lie.h"
#include "temp_dirs.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {
namespace testing_io {

// Random doubles use the whole mantissa, so a round trip that loses a bit shows.
inline Dataset MakeSmallDataset(unsigned seed = 7) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Dataset d;
  d.name = "io_test";
  d.target.type = "checkerboard";
  d.target.rows = 4;
  d.target.cols = 5;
  d.target.square = 0.05;
  MakeCheckerboardPoints(&d.target);
  d.camera.model = "pinhole-radtan";
  d.camera.width = 640;
  d.camera.height = 480;
  d.camera.detections_file = "cam0_corners.csv";
  const int64_t t0 = 1'700'000'000'000'000'000LL;  // PC clock, ns
  for (int i = 0; i < 6; ++i) {
    ImageObs im;
    im.stamp_ns = t0 + i * 33'333'333LL;
    for (int id = 0; id < 20; ++id) {
      if ((id + i) % 4 == 0) continue;  // a partial view
      im.ids.push_back(id);
      im.uv.emplace_back(320.0 + 300.0 * uni(rng), 240.0 + 230.0 * uni(rng));
    }
    d.images.push_back(im);
  }
  for (int i = 0; i < 200; ++i) {
    ImuSample s;
    s.stamp_ns = t0 - 100'000'000LL + i * 5'000'000LL;
    s.gyro = Eigen::Vector3d(uni(rng), uni(rng), uni(rng)) * 0.5;
    s.accel = Eigen::Vector3d(uni(rng), uni(rng), 9.81 + uni(rng));
    d.imu.push_back(s);
  }
  d.imu_file = "imu0.csv";
  for (int i = 0; i < 100; ++i) {
    RobotPose r;
    r.stamp_ns = -5'000'000'000LL + i * 10'000'000LL;  // robot clock, may be negative
    const double t = i * 0.01;
    r.T_base_tool = Pose::FromRotVec(Eigen::Vector3d(0.3 * std::sin(t), 0.2 * t + 0.01 * uni(rng), 3.0),
                                     Eigen::Vector3d(0.5 + 0.1 * std::sin(2 * t), uni(rng) * 1e-3, 0.8));
    d.robot.push_back(r);
  }
  d.robot_file = "robot_poses.csv";
  d.noise.corner_px = 0.3;
  d.noise.gyro_bias_random_walk = 1.0e-5;
  d.gravity_magnitude = 9.80665;
  d.marks_sigma = 0.01;
  CalibrationMark a;
  a.name = "A";
  a.point_in_target = Eigen::Vector3d(-0.05, -0.05, 0.0);
  a.measured_in_base = Eigen::Vector3d(0.61 + 1e-3 * uni(rng), 0.02, 0.003);
  CalibrationMark b;
  b.name = "B";
  b.point_in_target = Eigen::Vector3d(0.55, -0.05, 0.0);
  b.measured_in_base = Eigen::Vector3d(1.1, 0.33 + 1e-3 * uni(rng), -0.004);
  d.marks = {a, b};
  d.protocol = {{"time_sync", "x", 0.0, 0.4, 0.25, 0.2}, {"still", "", 0.4, 0.2, 0.0, 0.0},
                {"axis", "roll", 0.6, 0.4, 0.25, 0.2}};
  return d;
}

// A fresh folder under the system's temporary folder (removed at the test executable's end: TempDirRegistry).
inline std::string MakeTempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "rigcal_io_XXXXXX").string();
  if (!mkdtemp(tmpl.data())) return "";
  TempDirs().dirs.push_back(tmpl);
  return tmpl;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

}  // namespace testing_io
}  // namespace rigcal
