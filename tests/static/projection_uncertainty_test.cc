// Projection uncertainty (rigcal/solver/projection_uncertainty.h): Jacobians against central differences,
// unprojection round trip, a known-value case (pinhole, hand-made covariance), and the camera_only figure
// against mrcal 2.2 (Debian python3-mrcal) on Bouguet's corners (skipped when mrcal or the data is absent).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "rigcal/import/import.h"
#include "rigcal/models/camera.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "static_test_util.h"

namespace fs = std::filesystem;

namespace {

using rigcal::LensModel;

const double kRadTan[9] = {657.46, 657.95, 303.14, 242.57, -0.254, 0.1214, -2.1e-4, 2.0e-5, 0.01};
const double kEqui[9] = {380.0, 381.0, 320.5, 239.5, -0.02, 0.005, -0.001, 0.0002, 0.0};

// q of p with intrinsics in (2-vector).
Eigen::Vector2d Q(LensModel lens, const double* in, const Eigen::Vector3d& p) {
  double uv[2];
  EXPECT_TRUE(rigcal::Project(lens, in, p, uv));
  return Eigen::Vector2d(uv[0], uv[1]);
}

TEST(ProjectionUncertainty, JacobiansMatchCentralDifferences) {
  for (LensModel lens : {LensModel::kPinholeRadTan, LensModel::kEquidistant}) {
    const double* in0 = lens == LensModel::kEquidistant ? kEqui : kRadTan;
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.3, -0.2, 1.1), Eigen::Vector3d(-0.05, 0.4, 0.8)}) {
      Eigen::Matrix<double, 2, 9> Ji;
      Eigen::Matrix<double, 2, 3> Jp;
      ASSERT_TRUE(rigcal::ProjectionJacobians(lens, in0, p, &Ji, &Jp));
      for (int k = 0; k < 9; ++k) {
        double a[9], b[9];
        std::copy(in0, in0 + 9, a);
        std::copy(in0, in0 + 9, b);
        const double h = k < 4 ? 1e-3 : 1e-6;
        a[k] += h;
        b[k] -= h;
        const Eigen::Vector2d num = (Q(lens, a, p) - Q(lens, b, p)) / (2 * h);
        EXPECT_NEAR((Ji.col(k) - num).norm(), 0.0, 1e-6 * (1 + num.norm())) << rigcal::LensModelName(lens) << " " << k;
      }
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d h = 1e-6 * Eigen::Vector3d::Unit(k);
        const Eigen::Vector2d num = (Q(lens, in0, p + h) - Q(lens, in0, p - h)) / 2e-6;
        EXPECT_NEAR((Jp.col(k) - num).norm(), 0.0, 1e-5 * (1 + num.norm())) << rigcal::LensModelName(lens) << " p" << k;
      }
    }
  }
}

TEST(ProjectionUncertainty, UnprojectInvertsProjectOverTheImage) {
  for (LensModel lens : {LensModel::kPinholeRadTan, LensModel::kEquidistant}) {
    const double* in = lens == LensModel::kEquidistant ? kEqui : kRadTan;
    for (double u : {0.0, 160.0, 320.0, 639.0})
      for (double v : {0.0, 240.0, 479.0}) {
        Eigen::Vector3d ray;
        ASSERT_TRUE(rigcal::Unproject(lens, in, Eigen::Vector2d(u, v), &ray)) << u << " " << v;
        EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
        EXPECT_LT((Q(lens, in, 2.5 * ray) - Eigen::Vector2d(u, v)).norm(), 1e-9);
      }
  }
}

// Pinhole (no distortion), Cov = diag(s_fx^2, s_fy^2, s_cx^2, s_cy^2) plus a cx-fx correlation c:
//   u = fx x + cx: Var_u = x^2 s_fx^2 + 2 x c + s_cx^2, Var_v = y^2 s_fy^2 + s_cy^2, Cov_uv = 0,
// worst-direction stdev = sqrt(max(Var_u, Var_v)); independent of the range (the point is fixed in the camera).
TEST(ProjectionUncertainty, PinholeWithHandMadeCovarianceGivesTheAnalyticSigma) {
  const double in[9] = {500, 520, 319.5, 239.5, 0, 0, 0, 0, 0};
  const std::vector<std::string> names = {"camera.fx", "camera.fy", "camera.cx", "camera.cy", "T_tool_cam.tx"};
  const double sfx = 0.8, sfy = 0.5, scx = 0.3, scy = 0.4, c = 0.1;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(5, 5);
  cov.diagonal() << sfx * sfx, sfy * sfy, scx * scx, scy * scy, 1.0;
  cov(0, 2) = cov(2, 0) = c;
  cov(0, 4) = cov(4, 0) = 0.05;  // not an intrinsic: ignored
  for (double range : {0.7, std::numeric_limits<double>::infinity()}) {
    rigcal::ProjectionUncertaintyOptions o;
    o.range_m = range;
    o.grid_width = 5;
    o.grid_height = 4;
    const auto g = rigcal::ComputeProjectionUncertainty(LensModel::kPinholeRadTan, in, 640, 480, o,
                                                         rigcal::IntrinsicsOnlyCovariance(LensModel::kPinholeRadTan,
                                                                                          in, names, cov),
                                                         "hand-made");
    ASSERT_EQ(g.q.size(), 20u);
    double sum = 0, mx = 0;
    for (size_t k = 0; k < g.q.size(); ++k) {
      const double x = (g.q[k].x() - in[2]) / in[0], y = (g.q[k].y() - in[3]) / in[1];
      const double vu = x * x * sfx * sfx + 2 * x * c + scx * scx, vv = y * y * sfy * sfy + scy * scy;
      const double expect = std::sqrt(std::max(vu, vv));
      EXPECT_NEAR(g.worst[k], expect, 1e-12) << k;
      EXPECT_NEAR(g.rms[k], std::sqrt(0.5 * (vu + vv)), 1e-12) << k;
      sum += expect;
      mx = std::max(mx, expect);
    }
    EXPECT_NEAR(g.mean, sum / 20, 1e-12);
    EXPECT_NEAR(g.max, mx, 1e-12);
    EXPECT_NEAR(g.centre, std::max(scx, scy), 1e-12);  // x = y = 0 at the centre
  }
}

TEST(ProjectionUncertainty, WorstDirectionIsTheLargerEigenvalue) {
  Eigen::Matrix2d C;
  C << 1.0, -0.4, -0.4, 0.5;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  EXPECT_NEAR(rigcal::WorstDirectionStdev(C), std::sqrt(es.eigenvalues()[1]), 1e-14);
}

std::string Num(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

bool HaveMrcal() { return std::system("/usr/bin/python3 -c 'import mrcal' > /dev/null 2>&1") == 0; }

YAML::Node RunMrcal(const std::string& problem, double sigma, const std::string& range, int nx, int ny,
                    const std::string& out) {
  const std::string cmd = "/usr/bin/python3 " + std::string(RIGCAL_SOURCE_DIR) +
                          "/scripts/mrcal_projection_uncertainty.py " + problem + " --sigma " + Num(sigma) + " --range " + range + " --grid " + std::to_string(nx) + " " +
                          std::to_string(ny) + " --out " + out;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return YAML::LoadFile(out);
}

// The acceptance figure (issue 5): each grid pixel within 25 % of mrcal 2.2's worst-direction stdev, on the same
// corners with regularisation and outlier rejection off, OPENCV4 = pinhole-radtan with k3 fixed, mrcal given
// rigcal's a-posteriori pixel sigma. Both use the full state's covariance and mrcal's mean-frames mapping, so
// they agree far closer (checked to 1 %); the intrinsics-only figure is printed beside it.
TEST(ProjectionUncertainty, CameraOnlyMatchesMrcalOnBouguetCorners) {
  const std::string dir = rigcal_test::SharedData("bouguet_calib_example");
  if (!fs::exists(dir + "/corners.csv")) GTEST_SKIP() << dir << "/corners.csv absent (../shared/data not beside the checkout)";
  if (!HaveMrcal()) GTEST_SKIP() << "/usr/bin/python3 has no mrcal (apt-get install python3-mrcal; scripts/setup does)";
  rigcal::ImportOptions io;
  io.quiet = true;
  const std::string ds = rigcal_test::FreshDir("pu_bouguet");
  rigcal::WriteImport(rigcal::ImportBouguet(dir, io), ds);
  const rigcal::Dataset d = rigcal::LoadDataset(ds + "/problem.yaml");
  for (const std::string range : {"inf", "0.5"}) {
    // mrcal run on the same model (OpenCV's without k3) and every corner: the README's named configuration.
    rigcal::StaticConfig c =
        rigcal::LoadStaticConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only_bouguet.yaml");
    c.quiet = true;
    // mrcal propagates independent corner noise: the model's covariance is compared (the shipped time-correlation
    // check widens it 1.5-5.7x on these corners; README, Sigmas under errors correlated between images).
    c.time_correlation.enabled = false;
    rigcal::ProjectionUncertaintyOptions o;
    o.range_m = range == "inf" ? std::numeric_limits<double>::infinity() : std::stod(range);
    o.grid_width = 16;
    o.grid_height = 12;
    c.projection_uncertainty = o;
    const rigcal::Result r = rigcal::SolveStatic(d, c);
    const double sigma = r.extra["noise"]["corner_px"].as<double>();
    const YAML::Node m = RunMrcal(ds + "/problem.yaml", sigma, range, 16, 12, ds + "/mrcal_" + range + ".json");
    // Same optimum.
    const char* names[8] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};
    for (int k = 0; k < 8; ++k) {
      const double a = rigcal_test::Get(r, std::string("camera.") + names[k]).value, b = m["intrinsics"][k].as<double>();
      EXPECT_NEAR(a, b, k < 4 ? 1e-3 : 1e-6) << names[k];
    }
    const YAML::Node pu = r.extra["projection_uncertainty"];
    const YAML::Node rows = pu["grid_rows"];
    ASSERT_EQ(rows.size(), m["grid"].size());
    double worst_rel = 0;
    for (size_t k = 0; k < rows.size(); ++k) {
      EXPECT_NEAR(rows[k][0].as<double>(), m["grid"][k][0].as<double>(), 1e-9);
      EXPECT_NEAR(rows[k][1].as<double>(), m["grid"][k][1].as<double>(), 1e-9);
      const double a = rows[k][2].as<double>(), b = m["grid"][k][2].as<double>();
      const double rel = std::abs(a - b) / b;
      worst_rel = std::max(worst_rel, rel);
      EXPECT_LT(rel, 0.25) << "grid pixel " << k;
      EXPECT_LT(rel, 0.01) << "grid pixel " << k;
    }
    std::printf("range %s m, sigma_px %.5f (mrcal's own: %.5f): rigcal centre %.5f mean %.5f worst %.5f px; "
                "mrcal centre %.5f mean %.5f worst %.5f px; largest relative difference %.2e; "
                "intrinsics-only: centre %.5f mean %.5f worst %.5f px\n",
                range.c_str(), sigma, m["rms_px"].as<double>(), pu["centre"].as<double>(), pu["mean"].as<double>(),
                pu["worst"].as<double>(), m["centre"].as<double>(), m["mean"].as<double>(), m["max"].as<double>(),
                worst_rel, pu["intrinsics_only"]["centre"].as<double>(), pu["intrinsics_only"]["mean"].as<double>(),
                pu["intrinsics_only"]["worst"].as<double>());
    for (const char* s : {"centre", "mean"}) EXPECT_NEAR(pu[s].as<double>() / m[s].as<double>(), 1.0, 0.25) << s;
    EXPECT_NEAR(pu["worst"].as<double>() / m["max"].as<double>(), 1.0, 0.25);
  }
}

// `rigcal solve` with a camera_only configuration writes the grid beside result.yaml and the summary in it; a bad
// range is an input error (exit 2) naming the key, with nothing written.
TEST(ProjectionUncertainty, SolveWritesTheGridFileAndRejectsABadRange) {
  const std::string dir = rigcal_test::SharedData("bouguet_calib_example");
  if (!fs::exists(dir + "/corners.csv")) GTEST_SKIP() << dir << "/corners.csv absent";
  rigcal::ImportOptions io;
  io.quiet = true;
  const std::string ds = rigcal_test::FreshDir("pu_solve");
  rigcal::WriteImport(rigcal::ImportBouguet(dir, io), ds);
  const std::string cfg = rigcal_test::WriteText(
      ds + "/cam.yaml", "format: rigcal-camera-only-1\nfixed_intrinsics: [k3]\nprojection_uncertainty: {range: 1.5, grid: [6, 5]}\n");
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + ds + "/problem.yaml --config " + cfg + " --out " + ds + "/out --quiet"), 0);
  const YAML::Node y = YAML::LoadFile(ds + "/out/result.yaml");
  ASSERT_TRUE(y["projection_uncertainty"]);
  EXPECT_FALSE(y["projection_uncertainty"]["grid_rows"]);
  EXPECT_EQ(y["projection_uncertainty"]["grid_file"].as<std::string>(), rigcal::kProjectionUncertaintyFile);
  EXPECT_DOUBLE_EQ(y["projection_uncertainty"]["range"].as<double>(), 1.5);
  std::ifstream f(ds + "/out/" + rigcal::kProjectionUncertaintyFile);
  std::string line;
  int n = 0;
  double mx = 0;
  std::getline(f, line);
  EXPECT_EQ(line, "#u [px],v [px],worst_stdev [px],rms_stdev [px]");
  while (std::getline(f, line)) {
    ++n;
    double u, v, w, rr;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &u, &v, &w, &rr), 4) << line;
    EXPECT_GT(w, 0);
    EXPECT_LE(rr, w + 1e-15);
    mx = std::max(mx, w);
  }
  EXPECT_EQ(n, 30);
  EXPECT_DOUBLE_EQ(mx, y["projection_uncertainty"]["worst"].as<double>());
  const std::string bad = rigcal_test::WriteText(
      ds + "/bad.yaml", "format: rigcal-camera-only-1\nprojection_uncertainty: {range: -2}\n");
  EXPECT_EQ(rigcal_test::RunRigcal("solve " + ds + "/problem.yaml --config " + bad + " --out " + ds + "/out2 --quiet"), 2);
  EXPECT_FALSE(fs::exists(ds + "/out2"));
}

}  // namespace
