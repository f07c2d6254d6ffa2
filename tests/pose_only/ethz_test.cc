// ETH robot arm (../shared/data/ethz_robot_arm, real): the clock offset and the hand-eye transform from poses
// alone, with sigmas; the first and second half of the recording solved separately agree within their combined
// 3 sigma (sqrt(s1^2 + s2^2)) for clock.offset and every T_tool_cam entry (the acceptance of issue 6).
// The sigmas are the block jackknife's (covariance.method: block_jackknife, 4 s blocks): the recording's errors
// depend on the trajectory (the T_tool_cam translation from successive quarters scatters by ~6 mm against
// Newey-West sigmas of ~1 mm, while interleaved halves with the same pose coverage agree), which a Newey-West
// (HAC) sigma treats as noise correlated over 1 s and underestimates 2-3x; with the HAC sigmas the halves'
// ty and tz differ by 6.4 and 4.3 sigma (printed, marked as not meeting the acceptance).
// Also the direction of the target poses: as T_cam_target (the importer's inversion) T_base_target is constant
// to small residuals; taken as given, not. Figures printed. Skips when the data folder is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "rigcal/core/progress.h"
#include "rigcal/import/ethz.h"
#include "rigcal/solver/pose_only.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

std::string DataDir() { return std::string(RIGCAL_SHARED_DATA_DIR) + "/ethz_robot_arm"; }

PoseOnlyConfig Config(bool jackknife = true) {
  PoseOnlyConfig c = LoadPoseOnlyConfig(std::string(RIGCAL_SOURCE_DIR) + "/configs/pose_only.yaml");
  c.quiet = true;
  // The residuals stay correlated for ~3 s (autocorrelation of the position residuals 0.4 at 1 s, 0.2-0.3 at 3 s,
  // ~0 at 5-10 s): blocks of 4 s. The HAC sigmas (1 s window) are in covariance_other.
  c.covariance = jackknife ? rigcal::PoseCovariance::kBlockJackknife : rigcal::PoseCovariance::kHac;
  c.jackknife_block_s = 4.0;
  return c;
}

// The camera poses with PC stamps in [from, to) and the robot poses within 1 s around them (robot clock).
Dataset Slice(const Dataset& d, int64_t from, int64_t to) {
  Dataset s = d;
  s.target_poses.clear();
  for (const auto& o : d.target_poses)
    if (o.stamp_ns >= from && o.stamp_ns < to) s.target_poses.push_back(o);
  s.robot.clear();
  for (const auto& r : d.robot)
    if (r.stamp_ns >= from - 1000000000LL && r.stamp_ns < to + 1000000000LL) s.robot.push_back(r);
  return s;
}

void Print(const char* label, const Result& r, double wall) {
  auto v = [&](const char* n) { return r.Find(n)->value; };
  auto s = [&](const char* n) { return *r.Find(n)->sigma; };
  std::printf("ETH %-12s clock.offset %.3f +- %.3f ms; T_tool_cam t = (%.2f %.2f %.2f) +- (%.2f %.2f %.2f) mm, "
              "r = (%.3f %.3f %.3f) +- (%.3f %.3f %.3f) deg; residual RMS %.3f deg, %.2f mm; %ld poses; %.2f s\n",
              label, v("clock.offset") * 1e3, s("clock.offset") * 1e3, v("T_tool_cam.tx") * 1e3,
              v("T_tool_cam.ty") * 1e3, v("T_tool_cam.tz") * 1e3, s("T_tool_cam.tx") * 1e3, s("T_tool_cam.ty") * 1e3,
              s("T_tool_cam.tz") * 1e3, v("T_tool_cam.rx") * 180 / M_PI, v("T_tool_cam.ry") * 180 / M_PI,
              v("T_tool_cam.rz") * 180 / M_PI, s("T_tool_cam.rx") * 180 / M_PI, s("T_tool_cam.ry") * 180 / M_PI,
              s("T_tool_cam.rz") * 180 / M_PI, r.residuals.at("target_pose_rotation").rms * 180 / M_PI,
              r.residuals.at("target_pose_position").rms * 1e3, r.residuals.at("target_pose_rotation").count, wall);
}

class Ethz : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(DataDir())) GTEST_SKIP() << "ETH robot-arm data absent: " << DataDir();
  }
};

TEST_F(Ethz, HalvesAgreeWithinCombined3Sigma) {
  ImportOptions o;
  o.quiet = true;
  const Dataset d = ImportEthz(DataDir(), o).dataset;
  double t0 = WallSeconds();
  const Result full = SolvePoseOnly(d, Config());
  Print("full", full, WallSeconds() - t0);
  const int64_t a = d.target_poses.front().stamp_ns, b = d.target_poses.back().stamp_ns + 1, mid = a + (b - a) / 2;
  t0 = WallSeconds();
  const Result h1 = SolvePoseOnly(Slice(d, a, mid), Config());
  Print("first half", h1, WallSeconds() - t0);
  t0 = WallSeconds();
  const Result h2 = SolvePoseOnly(Slice(d, mid, b), Config());
  Print("second half", h2, WallSeconds() - t0);
  auto hac = [](const Result& r, const char* n) { return r.extra["covariance_other"]["sigma"][n].as<double>(); };
  ASSERT_EQ(h1.extra["noise"]["covariance_method"].as<std::string>(), "block_jackknife");
  ASSERT_EQ(h1.extra["covariance_other"]["method"].as<std::string>().rfind("hac", 0), 0u);
  for (const char* n : {"clock.offset", "T_tool_cam.tx", "T_tool_cam.ty", "T_tool_cam.tz", "T_tool_cam.rx",
                        "T_tool_cam.ry", "T_tool_cam.rz"}) {
    const Estimate *e1 = h1.Find(n), *e2 = h2.Find(n), *ef = full.Find(n);
    ASSERT_TRUE(e1 && e2 && ef && e1->sigma && e2->sigma && ef->sigma) << n;
    const double diff = std::abs(e1->value - e2->value);
    const double comb = std::hypot(*e1->sigma, *e2->sigma);
    const double comb_hac = std::hypot(hac(h1, n), hac(h2, n));
    std::printf("  %-14s half 1 %.6g +- %.3g, half 2 %.6g +- %.3g (jackknife): |difference| = %.2f combined sigma; "
                "with the HAC sigmas (%.3g, %.3g) %.2f%s\n", n, e1->value, *e1->sigma, e2->value, *e2->sigma,
                diff / comb, hac(h1, n), hac(h2, n), diff / comb_hac,
                diff > 3 * comb_hac ? "  <-- HAC: NOT within 3 sigma" : "");
    // The acceptance: within the combined 3 sigma of the halves' own (jackknife) sigmas.
    EXPECT_LT(diff, 3 * comb) << n;
    EXPECT_GT(*ef->sigma, 0.0) << n;
    // The jackknife covers more than the HAC window: it is not smaller for any entry of the full solve by more
    // than the jackknife's own sampling scatter (14 blocks: ~20 %).
    EXPECT_GT(*ef->sigma, 0.7 * hac(full, n)) << n;
  }
  for (const char* n : {"clock.offset", "T_tool_cam.tx", "T_tool_cam.ty", "T_tool_cam.tz", "T_tool_cam.rx"})
    std::printf("  %-14s full: sigma %.3g (block jackknife, %d blocks), hac %.3g\n", n, *full.Find(n)->sigma,
                full.extra["noise"]["block_jackknife_blocks"].as<int>(), hac(full, n));
  // The clock offset of README's table, -15.9 +- 0.6 ms (block-jackknife sigma): the estimate may move by less
  // than 3 of its own sigmas (1.8 ms; a larger change is a regression, or a change to explain and to record in the
  // table), and its sigma stays within a factor 2 of 0.6 ms. Residuals of about a degree and a few mm.
  const Estimate* offset = full.Find("clock.offset");
  EXPECT_NEAR(offset->value, -15.9e-3, 3 * *offset->sigma);
  EXPECT_GT(*offset->sigma, 0.3e-3);
  EXPECT_LT(*offset->sigma, 1.2e-3);
  EXPECT_LT(full.residuals.at("target_pose_rotation").rms, 2.0 * M_PI / 180);
  EXPECT_LT(full.residuals.at("target_pose_position").rms, 0.01);
}

TEST_F(Ethz, TargetPosesAreTargetFromCameraInTheFiles) {
  ImportOptions o;
  o.quiet = true;
  const Result inverted = SolvePoseOnly(ImportEthz(DataDir(), o, true).dataset, Config(false));
  const Result as_given = SolvePoseOnly(ImportEthz(DataDir(), o, false).dataset, Config(false));
  const double ri = inverted.residuals.at("target_pose_rotation").rms;
  const double pi = inverted.residuals.at("target_pose_position").rms;
  const double rg = as_given.residuals.at("target_pose_rotation").rms;
  const double pg = as_given.residuals.at("target_pose_position").rms;
  std::printf("ETH direction: inverted (T_target_cam in the file) %.3f deg / %.2f mm RMS; as given %.3f deg / "
              "%.2f mm RMS\n", ri * 180 / M_PI, pi * 1e3, rg * 180 / M_PI, pg * 1e3);
  EXPECT_LT(10 * ri, rg);
  EXPECT_LT(10 * pi, pg);
}

}  // namespace
}  // namespace rigcal
