// Helpers of the static-problem and solver tests: temporary folders, running the rigcal binary, estimates by name.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <cstdint>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/models/camera.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/static_problems.h"

namespace rigcal_test {

inline std::string SharedData(const std::string& folder) { return std::string(RIGCAL_SHARED_DATA_DIR) + "/" + folder; }

// A fresh empty folder under the test temp dir.
inline std::string FreshDir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / ("rigcal_static_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

inline std::string WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

// Exit status of `rigcal ARGS` (output discarded).
inline int RunRigcal(const std::string& args) {
  const std::string cmd = std::string(RIGCAL_BINARY) + " " + args + " > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// `rigcal solve PROBLEM` with camera_only as OpenCV (and mrcal) estimate: every corner, one configured pixel noise
// (0.3 px), no time-correlation widening or projection uncertainty, tolerances near machine precision, and the
// intrinsics `fixed` held (a YAML list: "[k3]" for OpenCV's default model, "[]" for none). The configuration goes to
// FreshDir(OUT + "_config"), the output to FreshDir(OUT); the result read back (runtime_error when the solve fails).
inline rigcal::Result SolveCameraOnlyAsOpenCv(const std::string& problem, const std::string& fixed,
                                              const std::string& out_name) {
  const std::string cdir = FreshDir(out_name + "_config");
  std::filesystem::create_directories(cdir);
  const std::string cfg = WriteText(
      cdir + "/camera_only_as_opencv.yaml",
      "format: rigcal-camera-only-1\nfixed_intrinsics: " + fixed + "\noutliers: {reject: false}\n"
      "noise: {corner_px: 0.3, estimate_from_residuals: false}\nprojection_uncertainty: {enabled: false}\n"
      "covariance: {time_correlation: false}\n"
      "solver: {max_iterations: 300, function_tolerance: 1.0e-15, gradient_tolerance: 1.0e-15, "
      "parameter_tolerance: 1.0e-14}\n");
  const std::string out = FreshDir(out_name);
  if (RunRigcal("solve " + problem + " --config " + cfg + " --out " + out) != 0)
    throw std::runtime_error("rigcal solve " + problem + " --config " + cfg + " failed");
  return rigcal::ReadResult(out + "/result.yaml");
}

inline const rigcal::Estimate& Get(const rigcal::Result& r, const std::string& name) {
  const rigcal::Estimate* e = r.Find(name);
  if (!e) throw std::runtime_error("no estimate " + name);
  return *e;
}

inline double Value(const rigcal::Result& r, const std::string& name) { return Get(r, name).value; }

// The estimate's sigma, -1 when it has none (held or fixed).
inline double Sigma(const rigcal::Result& r, const std::string& name) {
  const auto& e = Get(r, name);
  return e.sigma ? *e.sigma : -1.0;
}

inline rigcal::Pose PoseOf(const rigcal::Result& r, const std::string& pre) {
  return rigcal::Pose::FromRotVec(
      Eigen::Vector3d(Get(r, pre + ".rx").value, Get(r, pre + ".ry").value, Get(r, pre + ".rz").value),
      Eigen::Vector3d(Get(r, pre + ".tx").value, Get(r, pre + ".ty").value, Get(r, pre + ".tz").value));
}

// Simulated camera-only views: a 10x8 board (40 mm) seen from o.n poses, tilted up to o.tilt rad about x and y and
// 0.3 rad about the optical axis, its centre at (+-spread_x, +-spread_y, distance +- distance_spread) m in the
// camera; corners outside the 1280x960 image dropped; Gaussian pixel noise o.sigma_px (seeded); pinhole-radtan
// intrinsics `intr` (models/camera.h layout). Image i at o.first_stamp_ns + i s.
struct BoardViews {
  int n = 20;
  double sigma_px = 0.3;
  unsigned seed = 1;
  double tilt = 0.5;
  double spread_x = 0.15, spread_y = 0.1;
  double distance = 0.8, distance_spread = 0.2;
  int64_t first_stamp_ns = 0;
  // The board bent as mrcal's calobject_warp (m): corner (c, r) of the 10 x 8 board moves along the target's z by
  // warp[0] (1 - x_r^2) + warp[1] (1 - y_r^2), x_r = 2 c / 9 - 1, y_r = 2 r / 7 - 1. {0, 0}: flat.
  double warp[2] = {0.0, 0.0};
  // Each point's true place off the nominal one in the target's plane (m), by id; empty: as nominal.
  std::vector<Eigen::Vector2d> point_offsets;
};

// Point k of SimulateBoardViews' 10 x 8 board (id = row * 10 + col, 40 mm squares) bent by `warp` (m).
inline Eigen::Vector3d BentBoardPoint(int k, const double* warp) {
  const int c = k % 10, r = k / 10;
  const double xr = 2.0 * c / 9.0 - 1.0, yr = 2.0 * r / 7.0 - 1.0;
  return Eigen::Vector3d(0.04 * c, 0.04 * r, warp[0] * (1.0 - xr * xr) + warp[1] * (1.0 - yr * yr));
}

// Point k as the board of `o` has it: bent by o.warp and moved by o.point_offsets[k].
inline Eigen::Vector3d BoardPoint(int k, const BoardViews& o) {
  Eigen::Vector3d X = BentBoardPoint(k, o.warp);
  if (k < static_cast<int>(o.point_offsets.size())) X.head<2>() += o.point_offsets[k];
  return X;
}

inline rigcal::Dataset SimulateBoardViews(const double* intr, const BoardViews& o,
                                          std::vector<rigcal::Pose>* T_cam_target = nullptr) {
  rigcal::Dataset d;
  d.name = "sim_static";
  d.problem_file = "sim_static/problem.yaml";
  d.target.type = "checkerboard";
  d.target.cols = 10;
  d.target.rows = 8;
  d.target.square = 0.04;
  rigcal::MakeCheckerboardPoints(&d.target);
  d.camera.model = "pinhole-radtan";
  d.camera.width = 1280;
  d.camera.height = 960;
  d.camera.detections_file = "cam0_corners.csv";
  d.noise.corner_px = o.sigma_px;
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> N(0.0, o.sigma_px);
  const Eigen::Vector3d centre(0.18, 0.14, 0.0);
  for (int i = 0; i < o.n; ++i) {
    const double tx = o.tilt * U(rng), ty = o.tilt * U(rng);
    const Eigen::Quaterniond q = rigcal::ExpQ(Eigen::Vector3d(tx, ty, 0.3 * U(rng)));
    const Eigen::Vector3d at(o.spread_x * U(rng), o.spread_y * U(rng), o.distance + o.distance_spread * U(rng));
    const rigcal::Pose T(q, at - q * centre);
    rigcal::ImageObs im;
    im.stamp_ns = o.first_stamp_ns + static_cast<int64_t>(i) * 1000000000LL;
    for (size_t k = 0; k < d.target.points.size(); ++k) {
      double uv[2];
      if (!rigcal::Project(rigcal::LensModel::kPinholeRadTan, intr,
                           Eigen::Vector3d(T * BoardPoint(static_cast<int>(k), o)), uv))
        continue;
      const Eigen::Vector2d m(uv[0] + N(rng), uv[1] + N(rng));
      if (m.x() < 0 || m.y() < 0 || m.x() > 1279 || m.y() > 959) continue;
      im.ids.push_back(static_cast<int>(k));
      im.uv.push_back(m);
    }
    d.images.push_back(im);
    if (T_cam_target) T_cam_target->push_back(T);
  }
  return d;
}

}  // namespace rigcal_test
