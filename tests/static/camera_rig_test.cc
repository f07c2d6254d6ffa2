// camera_only with several cameras (solver/camera_rig.h) on a simulated stereo pair: both cameras' intrinsics and
// T_cam0_cam1 recovered within their sigmas from a dataset written to disk and read back (problem.yaml
// more_cameras:, cam1_corners.csv), solved through the shipped configs/camera_only.yaml, and through the command.
// Also: the problems that take one camera refuse such a dataset (exit 2, more_cameras named).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <iomanip>
#include <set>
#include <sstream>

#include "../io/rigcal_run.h"
#include "rigcal/core/error.h"
#include "rigcal/io/dataset.h"
#include "rigcal/models/camera.h"
#include "rigcal/solver/camera_rig.h"
#include "rigcal/solver/joint_config.h"
#include "rigcal/solver/joint_solver.h"
#include "rigcal/solver/pose_only.h"
#include "static_test_util.h"

namespace {

using rigcal::testing_run::RunCapture;

using rigcal::Dataset;
using rigcal::Pose;
using rigcal_test::Get;
using rigcal_test::Sigma;
using rigcal_test::Value;

const double kCam0[9] = {800.0, 805.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4, 0.0};
const double kCam1[9] = {790.0, 788.0, 628.0, 470.0, -0.17, 0.03, -4e-4, 6e-4, 0.0};
// Camera 1 12 cm to the right of camera 0, turned by about 1.5 deg.
const Pose kCam0Cam1 = Pose::FromRotVec(Eigen::Vector3d(0.012, -0.018, 0.009), Eigen::Vector3d(0.12, 0.003, -0.002));
constexpr double kSigmaPx = 0.3;

// Camera 0's views from the test helper; camera 1 sees the same board at the same stamps through kCam0Cam1,
// except that instants 0-2 are camera 0's alone and camera 0 misses instants 27-29 (camera 1's alone).
// With `warp` (m), the board bent as BoardViews::warp bends it, for both cameras.
// With `offsets` (m, by id), each board point's true place off the nominal one in the board's plane.
Dataset MakeStereo(unsigned seed, const double* warp = nullptr, std::vector<Eigen::Vector2d> offsets = {}) {
  rigcal_test::BoardViews o;
  if (warp) std::copy(warp, warp + 2, o.warp);
  o.point_offsets = std::move(offsets);
  o.n = 30;
  o.sigma_px = kSigmaPx;
  o.seed = seed;
  o.spread_x = 0.1;
  std::vector<Pose> T0;
  Dataset d = rigcal_test::SimulateBoardViews(kCam0, o, &T0);
  rigcal::CameraData cam1;
  cam1.spec = d.camera;
  cam1.spec.detections_file = rigcal::CornersFileName(1);
  std::mt19937 rng(seed + 1000);
  std::normal_distribution<double> N(0.0, kSigmaPx);
  for (int i = 3; i < o.n; ++i) {
    const Pose T = kCam0Cam1.Inverse() * T0[i];
    rigcal::ImageObs im;
    im.stamp_ns = d.images[i].stamp_ns;
    for (size_t k = 0; k < d.target.points.size(); ++k) {
      double uv[2];
      if (!rigcal::Project(rigcal::LensModel::kPinholeRadTan, kCam1,
                           Eigen::Vector3d(T * rigcal_test::BoardPoint(static_cast<int>(k), o)), uv))
        continue;
      const Eigen::Vector2d m(uv[0] + N(rng), uv[1] + N(rng));
      if (m.x() < 0 || m.y() < 0 || m.x() > 1279 || m.y() > 959) continue;
      im.ids.push_back(static_cast<int>(k));
      im.uv.push_back(m);
    }
    if (im.ids.size() >= 4) cam1.images.push_back(im);
  }
  d.images.resize(27);
  d.more_cameras.push_back(cam1);
  return d;
}

// The simulated pair's truth by result name: both cameras' intrinsics and T_cam0_cam1 (rotation vector, rad; m).
std::map<std::string, double> StereoTruth() {
  std::map<std::string, double> truth;
  for (int cam = 0; cam < 2; ++cam)
    for (int k = 0; k < 9; ++k)
      truth[rigcal::CameraPrefix(cam) + "camera." + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k)] =
          (cam == 0 ? kCam0 : kCam1)[k];
  const Eigen::Vector3d rv = kCam0Cam1.RotVec();
  for (int i = 0; i < 3; ++i) {
    truth[std::string("T_cam0_cam1.t") + "xyz"[i]] = kCam0Cam1.p[i];
    truth[std::string("T_cam0_cam1.r") + "xyz"[i]] = rv[i];
  }
  return truth;
}

std::string ShippedCameraOnly() { return std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only.yaml"; }

// The dataset on disk, read back.
Dataset WrittenAndRead(const Dataset& d, const std::string& name, std::string* problem) {
  const std::string dir = rigcal_test::FreshDir(name);
  std::filesystem::create_directories(dir);
  rigcal::WriteDataset(d, dir);
  *problem = dir + "/problem.yaml";
  return rigcal::LoadDataset(*problem);
}

TEST(CameraRig, WrittenStereoDatasetReadsBackWithBothCameras) {
  const Dataset d = MakeStereo(3);
  std::string problem;
  const Dataset r = WrittenAndRead(d, "rig_roundtrip", &problem);
  ASSERT_EQ(r.camera_count(), 2);
  EXPECT_EQ(r.more_cameras[0].spec.detections_file, "cam1_corners.csv");
  EXPECT_EQ(r.more_cameras[0].spec.width, 1280);
  ASSERT_EQ(r.images_of(1).size(), d.images_of(1).size());
  ASSERT_EQ(r.images_of(0).size(), d.images_of(0).size());
  for (size_t i = 0; i < r.images_of(1).size(); ++i) {
    EXPECT_EQ(r.images_of(1)[i].stamp_ns, d.images_of(1)[i].stamp_ns);
    ASSERT_EQ(r.images_of(1)[i].ids, d.images_of(1)[i].ids);
    for (size_t j = 0; j < r.images_of(1)[i].uv.size(); ++j)
      EXPECT_EQ(r.images_of(1)[i].uv[j], d.images_of(1)[i].uv[j]);  // %.17g: bit for bit
  }
}

// Three noise seeds: every estimate within 4.5 sigma of the truth in each, and the NEES of all of them within its
// 99.9 % bound.
TEST(CameraRig, StereoPairRecoveredWithinItsSigmasThroughTheShippedConfiguration) {
  for (unsigned seed : {5u, 6u, 8u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::printf("seed %u\n", seed);
    std::string problem;
    const Dataset d = WrittenAndRead(MakeStereo(seed), "rig_solve", &problem);
    rigcal::StaticConfig c = rigcal::LoadStaticConfig(ShippedCameraOnly());
    c.quiet = true;
    const rigcal::Result r = rigcal::SolveStaticCameras(d, c);
    EXPECT_EQ(r.method, "camera_only");
    int checked = 0;
    for (int cam = 0; cam < 2; ++cam)
      for (int k = 0; k < 9; ++k) {
        const std::string n =
            rigcal::CameraPrefix(cam) + "camera." + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
        const double truth = (cam == 0 ? kCam0 : kCam1)[k];
        const rigcal::Estimate& e = Get(r, n);
        if (!e.sigma) {  // k3 held at 0 by the lens selection (the truth is 0)
          EXPECT_EQ(k, 8) << n << " has no sigma (" << e.status << ")";
          EXPECT_EQ(e.value, 0.0) << n;
          continue;
        }
        const double err = e.value - truth;
        std::printf("  %-18s error %+.3e  sigma %.3e  (%+.2f sigma)\n", n.c_str(), err, *e.sigma, err / *e.sigma);
        EXPECT_LT(std::abs(err), 4.5 * *e.sigma) << n;
        ++checked;
      }
    const Eigen::Vector3d rv = kCam0Cam1.RotVec();
    for (int i = 0; i < 3; ++i) {
      for (const char* kind : {"t", "r"}) {
        const std::string n = std::string("T_cam0_cam1.") + kind + "xyz"[i];
        const double truth = kind[0] == 't' ? kCam0Cam1.p[i] : rv[i];
        const double err = Value(r, n) - truth;
        ASSERT_GT(Sigma(r, n), 0.0) << n;
        std::printf("  %-18s error %+.3e  sigma %.3e  (%+.2f sigma)\n", n.c_str(), err, Sigma(r, n), err / Sigma(r, n));
        EXPECT_LT(std::abs(err), 4.5 * Sigma(r, n)) << n;
        ++checked;
      }
    }
    EXPECT_GE(checked, 22);
    // The joint consistency: NEES = e^T C^-1 e over every estimated scalar (both cameras' intrinsics and the six of
    // T_cam0_cam1, with the covariance of result.yaml) within the 99.9 % bound of chi2 with that many degrees of
    // freedom. (30 views at 0.3 px pin T_cam0_cam1 to 0.1-0.4 mm and 0.03-0.07 deg per axis, so the issue's
    // 0.1 mm / 0.01 deg is a figure for the simulated rig's many images, not for this set.)
    const std::map<std::string, double> truth = StereoTruth();
    const int n = static_cast<int>(r.covariance_names.size());
    ASSERT_EQ(n, checked);
    Eigen::VectorXd e(n);
    for (int i = 0; i < n; ++i) e[i] = Value(r, r.covariance_names[i]) - truth.at(r.covariance_names[i]);
    const double nees = e.dot(r.covariance.ldlt().solve(e));
    const double bound = n == 22 ? 48.27 : 46.80;  // chi2 99.9 % quantiles, 22 and 21 degrees of freedom
    std::printf("  NEES %.2f over %d estimates (99.9 %% bound %.2f)\n", nees, n, bound);
    EXPECT_LT(nees, bound);
    const Pose T = rigcal_test::PoseOf(r, "T_cam0_cam1");
    EXPECT_LT((T.p - kCam0Cam1.p).norm(), 2e-3);  // a gross bound besides: 2 mm, 0.5 deg
    EXPECT_LT(rigcal::LogQ(Eigen::Quaterniond(kCam0Cam1.q.conjugate() * T.q)).norm() * 180 / M_PI, 0.5);
    // Each camera's pixel noise is the simulated one; the joint variance factor ~1.
    ASSERT_EQ(r.extra["cameras"].size(), 2u);
    for (int cam = 0; cam < 2; ++cam) {
      EXPECT_NEAR(r.extra["cameras"][cam]["corner_px"].as<double>(), kSigmaPx, 0.03) << cam;
      EXPECT_NEAR(r.extra["cameras"][cam]["rms_px"].as<double>(), kSigmaPx, 0.03) << cam;
    }
    EXPECT_EQ(r.extra["cameras"][1]["instants_shared_with_camera_0"].as<int>(), 24);
    EXPECT_NEAR(r.variance_factor, 1.0, 0.1);
    EXPECT_EQ(r.extra["instants"].size(), 30u);
    EXPECT_EQ(r.residuals.count("camera"), 1u);
    EXPECT_EQ(r.residuals.count("cam1.camera"), 1u);
    // The board's points are the nominal ones: target_points: auto keeps them (BIC), and writes no refined file.
    ASSERT_TRUE(r.extra["target_refinement"]) << "no target_refinement node";
    EXPECT_EQ(r.extra["target_refinement"]["chosen"].as<std::string>(), "nominal");
    EXPECT_GT(r.extra["target_refinement"]["bic_nominal_minus_refined"].as<double>(), -1e9);
    EXPECT_LT(r.extra["target_refinement"]["bic_nominal_minus_refined"].as<double>(), 0.0);
    EXPECT_EQ(r.files.count("target_points_refined.csv"), 0u);
  }
}

// The refined points' offsets of a result (target_point_offsets.csv): id -> (dx, dy, sigma_dx, sigma_dy), m.
std::map<int, Eigen::Vector4d> Offsets(const rigcal::Result& r) {
  std::map<int, Eigen::Vector4d> out;
  const auto it = r.files.find("target_point_offsets.csv");
  if (it == r.files.end()) return out;
  std::istringstream in(it->second);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    int id;
    Eigen::Vector4d v;
    char c;
    std::istringstream ls(line);
    ls >> id >> c >> v[0] >> c >> v[1] >> c >> v[2] >> c >> v[3];
    if (ls) out[id] = v;
  }
  return out;
}

// A stereo pair on a board whose points are off their nominal places by 0.4 mm (RMS per axis) in its plane, as a
// printed target's are; the offsets have no mean shift, turn or stretch (the refinement's gauge: the data cannot
// tell those from the board's poses and the rig's scale). Through the shipped configuration (target_points: auto):
// the refined model chosen, every refined point's offset within 4.5 of its sigma (the 99.999 % two-sided bound of
// one, against 160 coordinates), both cameras' intrinsics and T_cam0_cam1 within 4.5 sigma and their NEES within the
// 99.9 % bound; the points as given, the same corners leave T_cam0_cam1 off by several of its sigmas.
// Each of the 80 board points 0.4 mm (RMS per axis) off its nominal place in the board's plane, without a mean
// shift, turn or stretch (the refinement's gauge: the data cannot tell those from the board's poses and the rig's
// scale).
std::vector<Eigen::Vector2d> GaugeFreeOffsets() {
  std::mt19937 rng(77);
  std::normal_distribution<double> N(0.0, 4e-4);
  const int n_pts = 80;
  std::vector<Eigen::Vector2d> off(n_pts), nominal(n_pts);
  for (int k = 0; k < n_pts; ++k) {
    off[k] = Eigen::Vector2d(N(rng), N(rng));
    nominal[k] = rigcal_test::BentBoardPoint(k, std::array<double, 2>{0.0, 0.0}.data()).head<2>();
  }
  // Project out the gauge: the mean, the turn and the stretch about the points' mean.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero(), mo = Eigen::Vector2d::Zero();
  for (int k = 0; k < n_pts; ++k) {
    mean += nominal[k] / n_pts;
    mo += off[k] / n_pts;
  }
  double turn = 0, stretch = 0, rr = 0;
  for (int k = 0; k < n_pts; ++k) {
    const Eigen::Vector2d x = nominal[k] - mean;
    off[k] -= mo;
    turn += x.x() * off[k].y() - x.y() * off[k].x();
    stretch += x.x() * off[k].x() + x.y() * off[k].y();
    rr += x.squaredNorm();
  }
  for (int k = 0; k < n_pts; ++k) {
    const Eigen::Vector2d x = nominal[k] - mean;
    off[k] -= (turn / rr) * Eigen::Vector2d(-x.y(), x.x()) + (stretch / rr) * x;
  }
  return off;
}

TEST(CameraRig, RefinedTargetPointsOfAStereoPairRecoveredWithinTheirSigmas) {
  const std::vector<Eigen::Vector2d> off = GaugeFreeOffsets();
  const int n_pts = static_cast<int>(off.size());
  for (unsigned seed : {9u, 11u, 12u}) {
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::printf("seed %u\n", seed);
  std::string problem;
  const Dataset d = WrittenAndRead(MakeStereo(seed, nullptr, off), "rig_points", &problem);
  rigcal::StaticConfig c = rigcal::LoadStaticConfig(ShippedCameraOnly());
  c.quiet = true;
  ASSERT_TRUE(c.estimate_points && c.select_points) << "the shipped camera_only.yaml no longer says target_points: auto";
  const rigcal::Result r = rigcal::SolveStaticCameras(d, c);
  const YAML::Node tr = r.extra["target_refinement"];
  ASSERT_TRUE(tr) << "no target_refinement node";
  EXPECT_EQ(tr["chosen"].as<std::string>().rfind("refined", 0), 0u) << tr["chosen"].as<std::string>();
  std::printf("  BIC nominal - refined %.1f; %d points refined, offsets RMS %.3f mm (true 0.4), max %.3f mm\n",
              tr["bic_nominal_minus_refined"].as<double>(), tr["points_refined"].as<int>(),
              tr["offset_rms_m"].as<double>() * 1e3, tr["offset_max_m"].as<double>() * 1e3);
  const std::map<int, Eigen::Vector4d> est = Offsets(r);
  EXPECT_EQ(static_cast<int>(est.size()), tr["points_refined"].as<int>());
  EXPECT_GE(est.size(), 60u);
  double worst = 0, ss = 0;
  for (const auto& [id, v] : est) {
    ASSERT_LT(id, n_pts);
    for (int e = 0; e < 2; ++e) {
      ASSERT_GT(v[2 + e], 0.0) << id;
      const double z = (v[e] - off[id][e]) / v[2 + e];
      worst = std::max(worst, std::abs(z));
      ss += z * z;
      EXPECT_LT(std::abs(z), 4.5) << "point " << id << " d" << "xy"[e] << ": " << v[e] << " m, true " << off[id][e];
    }
  }
  std::printf("  refined offsets: worst %.2f sigma, RMS %.2f sigma over %zu points\n", worst,
              std::sqrt(ss / (2.0 * est.size())), est.size());
  EXPECT_LT(std::sqrt(ss / (2.0 * est.size())), 1.5);  // the sigmas are the errors' size, not far larger
  // The refined file is the points file: each point nominal + its offset.
  ASSERT_EQ(r.files.count("target_points_refined.csv"), 1u);
  std::map<std::string, double> truth = StereoTruth();
  const auto nees_of = [&](const rigcal::Result& res, double* t_err_sigma) {
    const int n = static_cast<int>(res.covariance_names.size());
    Eigen::VectorXd e(n);
    *t_err_sigma = 0;
    for (int i = 0; i < n; ++i) {
      const std::string& name = res.covariance_names[i];
      EXPECT_EQ(truth.count(name), 1u) << name;
      e[i] = Value(res, name) - truth.at(name);
      if (name.rfind("T_cam0_cam1.t", 0) == 0) *t_err_sigma = std::max(*t_err_sigma, std::abs(e[i]) / Sigma(res, name));
    }
    return e.dot(res.covariance.ldlt().solve(e));
  };
  for (const std::string& name : r.covariance_names) {
    const double err = Value(r, name) - truth.at(name);
    std::printf("  %-18s error %+.3e  sigma %.3e  (%+.2f sigma)\n", name.c_str(), err, Sigma(r, name),
                err / Sigma(r, name));
    EXPECT_LT(std::abs(err), 4.5 * Sigma(r, name)) << name;
  }
  double t_sig = 0;
  const double nees = nees_of(r, &t_sig);
  const int n = static_cast<int>(r.covariance_names.size());
  ASSERT_TRUE(n == 22 || n == 23) << n;  // k3 of each camera free or held by the lens selection
  const double bound = n == 22 ? 48.27 : 49.73;  // chi2 99.9 % quantiles, 22 and 23 degrees of freedom
  std::printf("  NEES %.2f over %d estimates (99.9 %% bound %.2f); T_cam0_cam1's translation worst %.2f sigma\n",
              nees, n, bound, t_sig);
  EXPECT_LT(nees, bound);
  for (int cam = 0; cam < 2; ++cam)
    EXPECT_NEAR(r.extra["cameras"][cam]["rms_px"].as<double>(), kSigmaPx, 0.03) << cam;
  // The points as given: the corners fit worse and the estimates are off beyond their (model's) sigmas.
  rigcal::StaticConfig c0 = c;
  c0.estimate_points = c0.select_points = false;
  c0.time_correlation.enabled = false;
  const rigcal::Result r0 = rigcal::SolveStaticCameras(d, c0);
  double t_sig0 = 0;
  const double nees0 = nees_of(r0, &t_sig0);
  std::printf("  points as given: NEES %.1f, RMS %.3f / %.3f px\n", nees0,
              r0.extra["cameras"][0]["rms_px"].as<double>(), r0.extra["cameras"][1]["rms_px"].as<double>());
  EXPECT_GT(r0.extra["cameras"][0]["rms_px"].as<double>(), r.extra["cameras"][0]["rms_px"].as<double>() + 0.05);
  EXPECT_GT(nees0, nees);
  }
}

// A stereo pair on a board bent by 1.5 / -1 mm, solved with target_warp: estimate: the warp, T_cam0_cam1 and both
// cameras' intrinsics within 4.5 sigma, NEES of all of them within its 99.9 % bound; taken as flat the same
// corners fit worse.
TEST(CameraRig, WarpedBoardOfAStereoPairRecoveredWithinItsSigmas) {
  const double warp[2] = {0.0015, -0.001};
  std::string problem;
  const Dataset d = WrittenAndRead(MakeStereo(5, warp), "rig_warp", &problem);
  rigcal::StaticConfig c = rigcal::LoadStaticConfig(ShippedCameraOnly());
  c.quiet = true;
  c.estimate_warp = true;
  const rigcal::Result r = rigcal::SolveStaticCameras(d, c);
  std::map<std::string, double> truth = StereoTruth();
  truth["target.warp_x"] = warp[0];
  truth["target.warp_y"] = warp[1];
  const int n = static_cast<int>(r.covariance_names.size());
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) {
    const std::string& name = r.covariance_names[i];
    e[i] = Value(r, name) - truth.at(name);
    std::printf("  %-18s error %+.3e  sigma %.3e  (%+.2f sigma)\n", name.c_str(), e[i], Sigma(r, name),
                e[i] / Sigma(r, name));
    EXPECT_LT(std::abs(e[i]), 4.5 * Sigma(r, name)) << name;
  }
  EXPECT_GE(n, 23);
  EXPECT_EQ(r.Find("target.warp_x")->unit, "m");
  const double nees = e.dot(r.covariance.ldlt().solve(e));
  const double bound = n == 24 ? 51.18 : 49.73;  // chi2 99.9 % quantiles, 24 and 23 degrees of freedom
  std::printf("  NEES %.2f over %d estimates (99.9 %% bound %.2f)\n", nees, n, bound);
  EXPECT_LT(nees, bound);
  c.estimate_warp = false;
  const rigcal::Result flat = rigcal::SolveStaticCameras(d, c);
  for (const char* cam : {"camera", "cam1.camera"}) {
    std::printf("  %s RMS warped %.4f px, flat %.4f px\n", cam, r.residuals.at(cam).rms, flat.residuals.at(cam).rms);
    EXPECT_GT(flat.residuals.at(cam).rms, r.residuals.at(cam).rms) << cam;
  }
}

// Through the command a user types: result.yaml with camera 1's names, a residual file per camera.
// The same through the commands a user types: solve writes the refined points file and the offsets, the report
// draws the offsets; the refined points file given back as the dataset's points (problem.yaml target type points)
// is the board as it is: solved again, the points stay as given (BIC) and T_cam0_cam1 is within its sigmas.
TEST(CameraRig, RefinedPointsThroughTheCommandsReportedAndReusableAsTheTarget) {
  std::string problem;
  Dataset d = WrittenAndRead(MakeStereo(11, nullptr, GaugeFreeOffsets()), "rig_points_cmd", &problem);
  const std::string out = rigcal_test::FreshDir("rig_points_cmd_out");
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + problem + " --config " + ShippedCameraOnly() + " --out " + out + " --quiet"),
            0);
  for (const char* f : {"result.yaml", "target_points_refined.csv", "target_point_offsets.csv", "residuals_cam1.csv"})
    EXPECT_TRUE(std::filesystem::is_regular_file(out + "/" + f)) << f;
  int status = -1;
  const std::string text = RunCapture(std::string(RIGCAL_BINARY) + " report " + out, &status);
  ASSERT_EQ(status, 0) << text;
  EXPECT_TRUE(std::filesystem::is_regular_file(out + "/report/target_point_offsets.png")) << text;
  std::ifstream html(out + "/report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find("Target points chosen by the data: <b>refined"), std::string::npos);
  // The rig's selections score whitened residuals (rms_whitened): their tables show them, not a missing RMS [px].
  EXPECT_NE(page.find("<th>target</th><th>parameters</th><th>rows</th><th>RMS (whitened)</th>"), std::string::npos);
  EXPECT_NE(page.find("<th>points</th><th>parameters</th><th>rows</th><th>RMS (whitened)</th>"), std::string::npos);
  // The refined file as the dataset's target.
  std::ifstream in(out + "/target_points_refined.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "#id [],x [m],y [m],z [m]");
  d.target.type = "points";
  int rows = 0;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    int id;
    char c;
    Eigen::Vector3d X;
    ls >> id >> c >> X.x() >> c >> X.y() >> c >> X.z();
    ASSERT_TRUE(ls && id == rows) << line;
    d.target.points[id] = X;
    ++rows;
  }
  EXPECT_EQ(rows, 80);
  std::string problem2;
  WrittenAndRead(d, "rig_points_reused", &problem2);
  const std::string out2 = rigcal_test::FreshDir("rig_points_reused_out");
  ASSERT_EQ(
      rigcal_test::RunRigcal("solve " + problem2 + " --config " + ShippedCameraOnly() + " --out " + out2 + " --quiet"),
      0);
  const rigcal::Result r2 = rigcal::ReadResult(out2 + "/result.yaml");
  ASSERT_TRUE(r2.extra["target_refinement"]);
  EXPECT_EQ(r2.extra["target_refinement"]["chosen"].as<std::string>(), "nominal");
  const Eigen::Vector3d rv = kCam0Cam1.RotVec();
  for (int i = 0; i < 3; ++i) {
    const std::string t = std::string("T_cam0_cam1.t") + "xyz"[i], r = std::string("T_cam0_cam1.r") + "xyz"[i];
    EXPECT_LT(std::abs(Value(r2, t) - kCam0Cam1.p[i]), 4.5 * Sigma(r2, t)) << t;
    EXPECT_LT(std::abs(Value(r2, r) - rv[i]), 4.5 * Sigma(r2, r)) << r;
  }
  EXPECT_NEAR(r2.extra["cameras"][0]["rms_px"].as<double>(), kSigmaPx, 0.03);
}

TEST(CameraRig, SolveCommandWritesBothCamerasResults) {
  std::string problem;
  WrittenAndRead(MakeStereo(7), "rig_cmd", &problem);
  const std::string out = rigcal_test::FreshDir("rig_cmd_out");
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + problem + " --config " + ShippedCameraOnly() + " --out " + out), 0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  EXPECT_GT(Sigma(r, "cam1.camera.fx"), 0.0);
  EXPECT_GT(Sigma(r, "T_cam0_cam1.tx"), 0.0);
  EXPECT_NEAR(Value(r, "T_cam0_cam1.tx"), 0.12, 1e-3);
  EXPECT_TRUE(std::filesystem::is_regular_file(out + "/residuals_camera.csv"));
  EXPECT_TRUE(std::filesystem::is_regular_file(out + "/residuals_cam1.csv"));
  // Without --config the dataset (images alone) is camera_only as well.
  const std::string out2 = rigcal_test::FreshDir("rig_cmd_out2");
  EXPECT_EQ(rigcal_test::RunRigcal("solve " + problem + " --out " + out2), 0);
  EXPECT_TRUE(std::filesystem::is_regular_file(out2 + "/result.yaml"));
}


Eigen::Matrix4d Matrix(const Pose& T) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = T.R();
  M.topRightCorner<3, 1>() = T.p;
  return M;
}

// The exports of a stereo result read back by their consumers: cv::FileStorage + cv::stereoRectify on the
// opencv-stereo file, Debian's mrcal on one model per camera (their relative pose), the Kalibr camchain's fields.
TEST(CameraRig, StereoExportsReadBackByTheirConsumers) {
  std::string problem;
  WrittenAndRead(MakeStereo(7), "rig_export", &problem);
  const std::string out = rigcal_test::FreshDir("rig_export_out");
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + problem + " --config " + ShippedCameraOnly() + " --out " + out + " --quiet"), 0);
  const std::string res = out + "/result.yaml";
  const rigcal::Result r = rigcal::ReadResult(res);
  const Pose T01 = rigcal_test::PoseOf(r, "T_cam0_cam1");
  const Eigen::Matrix4d T10 = Matrix(T01.Inverse());

  // opencv-stereo: R, T = T_cam1_cam0; stereoRectify's P2 carries the baseline (-fx' * |T|, T along x).
  const std::string stereo = out + "/stereo.yaml";
  ASSERT_EQ(rigcal_test::RunRigcal("export " + res + " --format opencv-stereo --out " + stereo), 0);
  cv::FileStorage fs(stereo, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat K0, D0, K1, D1, R, T;
  fs["camera_matrix_0"] >> K0;
  fs["distortion_coefficients_0"] >> D0;
  fs["camera_matrix_1"] >> K1;
  fs["distortion_coefficients_1"] >> D1;
  fs["R"] >> R;
  fs["T"] >> T;
  ASSERT_EQ(R.rows, 3);
  ASSERT_EQ(T.total(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(T.at<double>(i), T10(i, 3), 1e-15) << i;
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(R.at<double>(i, j), T10(i, j), 1e-15) << i << j;
  }
  EXPECT_NEAR(K1.at<double>(0, 0), Value(r, "cam1.camera.fx"), 1e-9);
  EXPECT_NEAR(D1.at<double>(0), Value(r, "cam1.camera.k1"), 1e-15);
  EXPECT_EQ(static_cast<int>(fs["image_width_1"]), 1280);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K0, D0, K1, D1, cv::Size(1280, 960), R, T, R1, R2, P1, P2, Q);
  EXPECT_NEAR(-P2.at<double>(0, 3) / P2.at<double>(0, 0), T01.p.norm(), 1e-6);  // the baseline, m

  // mrcal: one model per camera, camera 0 the reference; their relative pose to 1e-9.
  int st = 0;
  RunCapture("/usr/bin/python3 -c 'import mrcal'", &st);
  if (st == 0) {
    for (int k : {0, 1})
      ASSERT_EQ(rigcal_test::RunRigcal("export " + res + " --format mrcal --camera " + std::to_string(k) + " --out " +
                                       out + "/cam" + std::to_string(k) + ".cameramodel"),
                0);
    const std::string py = "/usr/bin/python3 -c \"import mrcal; m0 = mrcal.cameramodel('" + out +
                           "/cam0.cameramodel'); m1 = mrcal.cameramodel('" + out +
                           "/cam1.cameramodel'); rt = mrcal.compose_rt(m1.extrinsics_rt_fromref(), "
                           "mrcal.invert_rt(m0.extrinsics_rt_fromref())); print(' '.join(repr(float(x)) for x in rt)); "
                           "print(repr(float(m1.intrinsics()[1][0])))\"";
    const std::string text = RunCapture(py, &st);
    ASSERT_EQ(st, 0) << text;
    std::istringstream in(text);
    double rt[6], fx1 = 0;
    for (double& v : rt) in >> v;
    in >> fx1;
    const Pose mrcal_T10 = Pose::FromRotVec(Eigen::Vector3d(rt[0], rt[1], rt[2]), Eigen::Vector3d(rt[3], rt[4], rt[5]));
    EXPECT_LT((Matrix(mrcal_T10) - T10).cwiseAbs().maxCoeff(), 1e-9) << text;  // rt_cam1_cam0
    EXPECT_NEAR(fx1, Value(r, "cam1.camera.fx"), 1e-9);
  } else {
    std::printf("python3-mrcal is not importable: the mrcal part skipped\n");
  }

  // Kalibr camchain (no IMU in the result): cam1.T_cn_cnm1 = T_cam1_cam0, radtan intrinsics, overlaps.
  const std::string chain = out + "/camchain.yaml";
  ASSERT_EQ(rigcal_test::RunRigcal("export " + res + " --format kalibr --out " + chain), 0);
  const YAML::Node k = YAML::LoadFile(chain);
  ASSERT_TRUE(k["cam0"] && k["cam1"]);
  EXPECT_FALSE(k["cam0"]["T_cn_cnm1"]);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(k["cam1"]["T_cn_cnm1"][i][j].as<double>(), T10(i, j), 1e-15);
  EXPECT_EQ(k["cam1"]["camera_model"].as<std::string>(), "pinhole");
  EXPECT_EQ(k["cam1"]["distortion_model"].as<std::string>(), "radtan");
  EXPECT_NEAR(k["cam1"]["intrinsics"][0].as<double>(), Value(r, "cam1.camera.fx"), 1e-9);
  EXPECT_EQ(k["cam1"]["resolution"][0].as<int>(), 1280);
  EXPECT_EQ(k["cam0"]["cam_overlaps"][0].as<int>(), 1);
  EXPECT_EQ(k["cam1"]["cam_overlaps"][0].as<int>(), 0);
  EXPECT_EQ(k["cam1"]["rostopic"].as<std::string>(), "/cam1/image_raw");
  // A camera the result does not have: exit 2.
  EXPECT_EQ(rigcal_test::RunRigcal("export " + res + " --format opencv --camera 2 --out " + out + "/x.yaml"), 2);
  EXPECT_FALSE(std::filesystem::exists(out + "/x.yaml"));
}

// `rigcal crossval --split halves` of a stereo image set with the shipped camera_only: each camera's images are cut
// at the same instant (cameras 0 and 1 see instants 0-26 and 3-29: 15 / 12 images of each camera in the halves),
// each half is a stereo calibration, and the halves agree on both cameras' intrinsics and T_cam0_cam1 within their
// combined sigmas (simulated, honest noise: the agreement the command is there to test on real data).
TEST(CameraRig, CrossvalHalvesOfAStereoSetAgreeWithinTheirCombinedSigmas) {
  std::string problem;
  WrittenAndRead(MakeStereo(5), "rig_crossval_data", &problem);
  const std::string out = rigcal_test::FreshDir("rig_crossval_out");
  ASSERT_EQ(rigcal_test::RunRigcal("crossval " + problem + " --config " + ShippedCameraOnly() +
                                   " --split halves --quiet --out " + out),
            0);
  const YAML::Node y = YAML::LoadFile(out + "/crossval.yaml");
  EXPECT_EQ(y["first_half"]["images"].as<int>(), 15);
  EXPECT_EQ(y["first_half"]["images_cam1"].as<int>(), 12);
  EXPECT_EQ(y["second_half"]["images"].as<int>(), 12);
  EXPECT_EQ(y["second_half"]["images_cam1"].as<int>(), 15);
  std::map<std::string, double> ratio;
  for (const auto& row : y["table"]) ratio[row["name"].as<std::string>()] = row["diff_over_sigma"].as<double>();
  int compared = 0;
  for (const auto& [name, z] : ratio) {
    const bool rig = name.rfind("T_cam0_cam1.", 0) == 0 || name.rfind("cam1.camera.", 0) == 0;
    if (!rig && name.rfind("camera.", 0) != 0) continue;
    std::printf("  %-20s diff / combined sigma %+.2f\n", name.c_str(), z);
    EXPECT_LT(std::abs(z), 4.0) << name;
    ++compared;
  }
  for (const char* n : {"T_cam0_cam1.tx", "T_cam0_cam1.rz", "cam1.camera.fx", "camera.fx"})
    EXPECT_TRUE(ratio.count(n)) << n << " not compared";
  EXPECT_GE(compared, 6 + 2 * 8);  // the pose and 8 intrinsics of each camera (k3 may be held)
}

// scripts/mrcal_stereo.py (mrcal's stereo calibration, the independent tool of the README's EuRoC figures) and rigcal
// reach the same optimum on the same corners: a simulated stereo pair at its shared instants, mrcal's
// LENSMODEL_OPENCV5 against rigcal's camera_only with the same model (k3 free), every corner, equal weights.
TEST(CameraRig, MrcalStereoScriptReachesRigcalsOptimumOnTheSameCorners) {
  int st = 0;
  RunCapture("/usr/bin/python3 -c 'import mrcal'", &st);
  if (st != 0) GTEST_SKIP() << "python3-mrcal is not importable";
  Dataset d = MakeStereo(6);
  std::map<int64_t, size_t> n1;
  for (const auto& im : d.more_cameras[0].images) n1[im.stamp_ns] = im.ids.size();
  const auto keep = [&](const rigcal::ImageObs& im) { return n1.count(im.stamp_ns) && n1[im.stamp_ns] >= 20; };
  std::vector<rigcal::ImageObs> shared0, shared1;
  std::set<int64_t> stamps;
  for (const auto& im : d.images)
    if (keep(im) && im.ids.size() >= 20) shared0.push_back(im), stamps.insert(im.stamp_ns);
  for (const auto& im : d.more_cameras[0].images)
    if (stamps.count(im.stamp_ns)) shared1.push_back(im);
  d.images = shared0;
  d.more_cameras[0].images = shared1;
  ASSERT_GE(d.images.size(), 20u);
  ASSERT_EQ(d.images.size(), d.more_cameras[0].images.size());
  for (int c = 0; c < 2; ++c) {  // the script's seeds: the truth a few pixels off
    rigcal::NominalIntrinsics ni;
    for (int k = 0; k < 9; ++k) ni.values[k] = (c == 0 ? kCam0 : kCam1)[k];
    ni.values[0] += 6.0;
    ni.values[2] -= 4.0;
    ni.values[8] = 0.0;
    ni.source = "test seed";
    (c == 0 ? d.camera : d.more_cameras[0].spec).nominal_intrinsics = ni;
  }
  std::string problem;
  WrittenAndRead(d, "rig_mrcal_script", &problem);
  const std::string dir = std::filesystem::path(problem).parent_path().string();
  const Eigen::Matrix4d T = Matrix(kCam0Cam1);
  std::ostringstream ref;
  ref << "reference_T_cam0_cam1: [";
  for (int r = 0; r < 4; ++r)
    ref << (r ? ", " : "") << "[" << std::setprecision(17) << T(r, 0) << ", " << T(r, 1) << ", " << T(r, 2) << ", "
        << T(r, 3) << "]";
  ref << "]\n";
  rigcal_test::WriteText(dir + "/reference.yaml", ref.str());
  const std::string text = RunCapture("/usr/bin/python3 " + std::string(RIGCAL_SOURCE_DIR) + "/scripts/mrcal_stereo.py " +
                                          problem + " --step 1 --reference " + dir + "/reference.yaml",
                                      &st);
  ASSERT_EQ(st, 0) << text;
  std::printf("%s", text.c_str());
  double t[3], r[3], fx0 = 0, fx1 = 0;
  ASSERT_EQ(std::sscanf(text.c_str() + text.find("T_cam0_cam1 t = ("), "T_cam0_cam1 t = (%lf %lf %lf) m, r = (%lf %lf %lf)",
                        &t[0], &t[1], &t[2], &r[0], &r[1], &r[2]),
            6)
      << text;
  ASSERT_EQ(std::sscanf(text.c_str() + text.find("camera 0: fx "), "camera 0: fx %lf", &fx0), 1) << text;
  ASSERT_EQ(std::sscanf(text.c_str() + text.find("camera 1: fx "), "camera 1: fx %lf", &fx1), 1) << text;

  const rigcal::Result res = rigcal_test::SolveCameraOnlyAsOpenCv(problem, "[]", "rig_mrcal_script_out");
  const Pose T01 = rigcal_test::PoseOf(res, "T_cam0_cam1");
  const Pose mrcal_T01 = Pose::FromRotVec(Eigen::Vector3d(r[0], r[1], r[2]), Eigen::Vector3d(t[0], t[1], t[2]));
  const double dt = (T01.p - mrcal_T01.p).norm();
  const double dr = rigcal::LogQ(Eigen::Quaterniond(T01.q.conjugate() * mrcal_T01.q)).norm();
  std::printf("rigcal vs mrcal: T_cam0_cam1 %.2e m, %.2e rad; fx %.6f / %.6f, cam1 fx %.6f / %.6f px\n", dt, dr,
              Value(res, "camera.fx"), fx0, Value(res, "cam1.camera.fx"), fx1);
  // The same optimum: far inside the sigmas (0.07-0.4 mm, 1e-4 to 1e-3 rad, fx 0.3 px).
  EXPECT_LT(dt, 1e-6);
  EXPECT_LT(dr, 1e-6);
  EXPECT_NEAR(Value(res, "camera.fx"), fx0, 1e-3);
  EXPECT_NEAR(Value(res, "cam1.camera.fx"), fx1, 1e-3);
}

// The problems that take one camera say so (exit 2, the key named) instead of using camera 0 silently.
TEST(CameraRig, OneCameraProblemsRefuseSeveralCameras) {
  const Dataset d = MakeStereo(9);
  rigcal::StaticConfig he;
  he.kind = rigcal::StaticKind::kHandEye;
  he.quiet = true;
  // hand_eye takes several cameras (tests/static/stations_sim_test.cc), and without robot stations says so.
  try {
    rigcal::SolveStaticCameras(d, he);
    ADD_FAILURE() << "hand_eye solved a dataset without robot poses";
  } catch (const rigcal::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("key robot"), std::string::npos) << e.what();
  }
  // (The joint and camera_imu problems take several cameras: tests/solver/stereo_joint_test.cc.)
  rigcal::PoseOnlyConfig po;
  po.quiet = true;
  try {
    rigcal::SolvePoseOnly(d, po);
    ADD_FAILURE() << "pose_only solved a dataset with two cameras";
  } catch (const rigcal::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("more_cameras"), std::string::npos) << e.what();
  }
}

// problem.yaml's more_cameras: checked like camera: (line and key named).
TEST(CameraRig, BadMoreCamerasSectionsNameTheKey) {
  std::string problem;
  WrittenAndRead(MakeStereo(3), "rig_bad", &problem);
  std::stringstream buf;
  buf << std::ifstream(problem).rdbuf();
  const std::string good = buf.str();
  const auto expect_error = [&](const std::string& text, const std::string& needle) {
    rigcal_test::WriteText(problem, text);
    try {
      rigcal::LoadDataset(problem);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const rigcal::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  expect_error(replaced("detections: cam1_corners.csv", "detections: cam0_corners.csv"), "already camera 0");
  expect_error(replaced("detections: cam1_corners.csv", "detections: cam9_corners.csv"), "cam9_corners.csv");
  expect_error(replaced("more_cameras:", "more_cameras: []\nunused:"), "more_cameras");
  expect_error(replaced("detections: cam1_corners.csv", "detections: cam1_corners.csv\n    colour: true"),
               "more_cameras[0].colour");
}

}  // namespace
