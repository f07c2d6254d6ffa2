// The cross-validation's bookkeeping by known values: which samples go into which half, which station is left
// out, and the statistics of the two tables.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/crossval/crossval.h"

namespace rigcal {
namespace {

constexpr int64_t kEpoch = 1700000000000000000LL;  // ns: epoch stamps must not lose precision
constexpr int64_t kMs = 1000000LL;

// PC streams over [0, 10] s after kEpoch: IMU at 10 Hz, images at 5 Hz, target poses at 2 Hz; robot poses
// at 10 Hz on a clock 2 s ahead (t_robot = t_pc + 2 s), over the same instants.
Dataset Recording() {
  Dataset d;
  d.problem_file = "recording/problem.yaml";
  for (int k = 0; k <= 100; ++k) {
    d.imu.push_back(ImuSample{kEpoch + k * 100 * kMs, {}, {}});
    d.robot.push_back(RobotPose{kEpoch + 2000 * kMs + k * 100 * kMs, Pose()});
  }
  for (int k = 0; k <= 50; ++k) {
    ImageObs im;
    im.stamp_ns = kEpoch + k * 200 * kMs;
    d.images.push_back(im);
  }
  for (int k = 0; k <= 20; ++k) d.target_poses.push_back(TargetPoseObs{kEpoch + k * 500 * kMs, Pose()});
  return d;
}

std::pair<int64_t, int64_t> P(int64_t a, int64_t b) { return {a, b}; }

template <typename T>
std::pair<int64_t, int64_t> Span(const std::vector<T>& v) {
  return {v.front().stamp_ns - kEpoch, v.back().stamp_ns - kEpoch};
}

TEST(SplitHalves, CutsEveryStreamAtTheSameInstantOnItsOwnClockWithTheMargin) {
  const Dataset d = Recording();
  SplitClock clock;
  clock.offset = 2.0;
  clock.camera_latency = 0.05;  // an image stamped t was taken at t - 50 ms
  HalvesOptions o;
  o.margin_s = 0.25;
  const HalvesSplit s = SplitHalves(d, clock, o);
  EXPECT_EQ(s.cut_pc_ns, kEpoch + 5000 * kMs);  // the middle of the PC recording
  EXPECT_EQ(s.cut_robot_ns, kEpoch + 7000 * kMs);
  EXPECT_DOUBLE_EQ(s.margin_s, 0.25);
  // IMU: first t < 4.75 s (0 .. 4.7: 48 samples), second t >= 5.25 s (5.3 .. 10: 48 samples).
  EXPECT_EQ(s.first.imu.size(), 48u);
  EXPECT_EQ(Span(s.first.imu), P(0, 4700 * kMs));
  EXPECT_EQ(s.second.imu.size(), 48u);
  EXPECT_EQ(Span(s.second.imu), P(5300 * kMs, 10000 * kMs));
  // Images by their exposure t - 50 ms: first stamps 0 .. 4.6 s (4.8 - 0.05 = 4.75 is not before the margin),
  // second 5.4 .. 10 s (5.2 - 0.05 < 5.25).
  EXPECT_EQ(Span(s.first.images), P(0, 4600 * kMs));
  EXPECT_EQ(s.first.images.size(), 24u);
  EXPECT_EQ(Span(s.second.images), P(5400 * kMs, 10000 * kMs));
  EXPECT_EQ(s.second.images.size(), 24u);
  // Target poses at 2 Hz: 0 .. 4.5 s and 5.5 .. 10 s.
  EXPECT_EQ(Span(s.first.target_poses), P(0, 4500 * kMs));
  EXPECT_EQ(Span(s.second.target_poses), P(5500 * kMs, 10000 * kMs));
  // Robot, its own clock: split at 7 s without a margin (the PC samples are inside by the margin).
  EXPECT_EQ(Span(s.first.robot), P(2000 * kMs, 6900 * kMs));
  EXPECT_EQ(Span(s.second.robot), P(7000 * kMs, 12000 * kMs));
  EXPECT_EQ(s.first.robot.size() + s.second.robot.size(), d.robot.size());
}

TEST(SplitHalves, TheDriftMovesTheRobotCutAndAGivenCutIsTaken) {
  SplitClock clock;
  clock.offset = 2.0;
  clock.drift = 1e-3;  // t_robot = t_pc + 2 + 1e-3 (t_pc - t_pc_first)
  HalvesOptions o;
  o.margin_s = 0.0;
  o.cut_s = 3.0;
  const HalvesSplit s = SplitHalves(Recording(), clock, o);
  EXPECT_EQ(s.cut_pc_ns, kEpoch + 3000 * kMs);
  EXPECT_EQ(s.cut_robot_ns, kEpoch + 5003 * kMs);
  EXPECT_EQ(Span(s.first.imu), P(0, 2900 * kMs));
  EXPECT_EQ(Span(s.second.imu), P(3000 * kMs, 10000 * kMs));
  EXPECT_EQ(Span(s.first.robot), P(2000 * kMs, 5000 * kMs));
  EXPECT_EQ(Span(s.second.robot).first, 5100 * kMs);
}

TEST(SplitHalves, OnlyARobotBesidePcStreamsNeedsTheClock) {
  Dataset d = Recording();
  EXPECT_TRUE(SplitNeedsClock(d));
  d.robot_discrete = true;
  EXPECT_FALSE(SplitNeedsClock(d));
  d.robot.clear();
  EXPECT_FALSE(SplitNeedsClock(d));
}

TEST(SplitHalves, StationsAreSplitByCountWithoutMarginOrClock) {
  Dataset d;
  for (int k = 0; k < 7; ++k) {
    ImageObs im;
    im.stamp_ns = k;  // station index on both clocks, as the importers write it
    d.images.push_back(im);
    d.robot.push_back(RobotPose{k, Pose()});
  }
  d.robot_discrete = true;
  SplitClock clock;
  clock.offset = 5.0;  // a station set has no robot-PC offset to apply
  const HalvesSplit s = SplitHalves(d, clock, HalvesOptions());
  EXPECT_EQ(s.margin_s, 0.0);
  EXPECT_EQ(s.cut_pc_ns, 3);
  EXPECT_EQ(s.cut_robot_ns, 3);
  ASSERT_EQ(s.first.images.size(), 3u);
  ASSERT_EQ(s.second.images.size(), 4u);
  EXPECT_EQ(s.first.robot.back().stamp_ns, 2);
  EXPECT_EQ(s.second.robot.front().stamp_ns, 3);
}

TEST(SplitHalves, AnEmptyHalfIsBadInputNamingTheOption) {
  HalvesOptions o;
  o.margin_s = 6.0;  // wider than either half
  try {
    SplitHalves(Recording(), SplitClock(), o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "--cut");
  }
  o.margin_s = 0.1;
  o.cut_s = 12.0;
  EXPECT_THROW(SplitHalves(Recording(), SplitClock(), o), InputError);
}

TEST(LeaveOneStationOut, DropsTheStationsRobotPoseAndItsImages) {
  Dataset d;
  for (int k = 0; k < 5; ++k) {
    d.robot.push_back(RobotPose{10 * k, Pose()});
    ImageObs im;
    im.stamp_ns = 10 * k;
    d.images.push_back(im);
  }
  d.robot_discrete = true;
  const StationSet s = Stations(d);
  EXPECT_TRUE(s.robot);
  ASSERT_EQ(s.stamps.size(), 5u);
  const Dataset w = WithoutStation(d, s, 2);
  ASSERT_EQ(w.robot.size(), 4u);
  ASSERT_EQ(w.images.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_NE(w.robot[i].stamp_ns, 20);
    EXPECT_NE(w.images[i].stamp_ns, 20);
  }
  // A continuous recording has no stations; an image set without robot has one per image.
  d.robot_discrete = false;
  EXPECT_THROW(Stations(d), InputError);
  d.robot.clear();
  EXPECT_FALSE(Stations(d).robot);
  EXPECT_EQ(WithoutStation(d, Stations(d), 0).images.front().stamp_ns, 10);
  d.images.resize(2);
  EXPECT_THROW(Stations(d), InputError);
}

// Several cameras: camera 1's images are cut at the same instant on its own exposure clock (its latency from the
// result's cam1.clock.camera_latency, camera 0's when the result has none), and leave-one-out takes each instant
// of any camera as one station, with every camera's image of it.
TEST(SplitHalves, EachCamerasImagesAreCutAtTheSameInstantWithItsOwnLatency) {
  Dataset d = Recording();
  CameraData cam1;
  for (int k = 0; k <= 50; ++k) {
    ImageObs im;
    im.stamp_ns = kEpoch + k * 200 * kMs + 100 * kMs;  // stamped 100 ms after camera 0's images
    cam1.images.push_back(im);
  }
  d.more_cameras.push_back(cam1);
  Result r;
  Estimate l0, l1;
  l0.name = "clock.camera_latency";
  l0.value = 0.0;
  l1.name = "cam1.clock.camera_latency";
  l1.value = 0.1;  // s: camera 1's exposure is at its stamp - 100 ms, camera 0's instant
  r.estimates = {l0, l1};
  const SplitClock clock = SplitClockOf(r);
  ASSERT_EQ(clock.more_camera_latencies.size(), 1u);
  EXPECT_EQ(clock.LatencyOf(1), 0.1);
  EXPECT_EQ(clock.LatencyOf(2), 0.0);  // a camera the result has no latency for: camera 0's
  HalvesOptions o;
  o.cut_s = 5.0;
  o.margin_s = 0.5;
  const HalvesSplit s = SplitHalves(d, clock, o);
  ASSERT_EQ(s.first.more_cameras.size(), 1u);
  // Camera 0: images before 4.5 s and from 5.5 s; camera 1 the same exposures, 100 ms later on its stamps.
  EXPECT_EQ(Span(s.first.images), P(0, 4400 * kMs));
  EXPECT_EQ(Span(s.second.images), P(5600 * kMs, 10000 * kMs));
  EXPECT_EQ(Span(s.first.more_cameras[0].images), P(100 * kMs, 4500 * kMs));
  EXPECT_EQ(Span(s.second.more_cameras[0].images), P(5700 * kMs, 10100 * kMs));
  // On camera 0's latency instead (0), camera 1's image stamped 4.5 s falls into the margin and the one stamped
  // 5.5 s (exposed at 5.4 s, in the margin) into the second half.
  const HalvesSplit s0 = SplitHalves(d, SplitClock(), o);
  EXPECT_EQ(Span(s0.first.more_cameras[0].images), P(100 * kMs, 4300 * kMs));
  EXPECT_EQ(Span(s0.second.more_cameras[0].images), P(5500 * kMs, 10100 * kMs));
  // A half without camera 1's images names the camera.
  Dataset gap = d;
  gap.more_cameras[0].images.resize(10);  // camera 1 only in the first 2 s
  try {
    SplitHalves(gap, clock, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "--cut");
    EXPECT_NE(std::string(e.what()).find("images of camera 1"), std::string::npos) << e.what();
  }
}

TEST(LeaveOneStationOut, SeveralCamerasHaveOneStationPerInstantOfAnyCamera) {
  Dataset d;
  CameraData cam1;
  for (int k = 0; k < 4; ++k) {
    ImageObs im;
    im.stamp_ns = 10 * k;  // camera 0 at 0, 10, 20, 30
    d.images.push_back(im);
    im.stamp_ns = 10 * k + 10;  // camera 1 at 10, 20, 30, 40
    cam1.images.push_back(im);
  }
  d.more_cameras.push_back(cam1);
  const StationSet s = Stations(d);
  EXPECT_FALSE(s.robot);
  EXPECT_EQ(s.stamps, (std::vector<int64_t>{0, 10, 20, 30, 40}));
  const Dataset w = WithoutStation(d, s, 2);  // the instant 20 ns: both cameras' images of it
  ASSERT_EQ(w.images.size(), 3u);
  ASSERT_EQ(w.more_cameras[0].images.size(), 3u);
  for (const auto* v : {&w.images, &w.more_cameras[0].images})
    for (const ImageObs& im : *v) EXPECT_NE(im.stamp_ns, 20);
  const Dataset last = WithoutStation(d, s, 4);  // camera 1's lone instant
  EXPECT_EQ(last.images.size(), 4u);
  EXPECT_EQ(last.more_cameras[0].images.size(), 3u);
}

Estimate E(const std::string& name, double value, std::optional<double> sigma, const std::string& unit) {
  Estimate e;
  e.name = name;
  e.value = value;
  e.sigma = sigma;
  e.unit = unit;
  return e;
}

// A result with camera.fx, a pose's rotation vector `r` and a fixed clock.drift.
Result Make(double fx, double sigma_fx, const Eigen::Vector3d& r, double sigma_r) {
  Result res;
  res.estimates = {E("camera.fx", fx, sigma_fx, "px"), E("T_tool_cam.rx", r.x(), sigma_r, "rad"),
                   E("T_tool_cam.ry", r.y(), sigma_r, "rad"), E("T_tool_cam.rz", r.z(), sigma_r, "rad"),
                   E("clock.drift", 0.0, std::nullopt, "1")};
  return res;
}

TEST(CompareHalves, DifferencesAreSetAgainstTheCombinedSigmaWithRotationsInTheLeftTangent) {
  // R2 = Exp(delta) R1 with delta = (0.003, -0.002, 0.001) about a large rotation R1: the rotation vectors'
  // difference is not delta, Log(R2 R1^T) is.
  const Eigen::Vector3d r1(0.4, -2.1, 1.2), delta(0.003, -0.002, 0.001);
  const Eigen::Vector3d r2 = LogQ(Eigen::Quaterniond(ExpQ(delta) * ExpQ(r1)));
  const std::vector<HalvesRow> rows = CompareHalves(Make(600.0, 3.0, r1, 1e-3), Make(608.0, 4.0, r2, 2e-3));
  ASSERT_EQ(rows.size(), 4u);  // clock.drift has no sigma
  EXPECT_EQ(rows[0].name, "camera.fx");
  EXPECT_DOUBLE_EQ(rows[0].diff, 8.0);
  EXPECT_DOUBLE_EQ(rows[0].sigma, 5.0);
  EXPECT_DOUBLE_EQ(rows[0].ratio, 1.6);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(rows[1 + k].diff, delta[k], 1e-12) << rows[1 + k].name;
    EXPECT_NEAR(rows[1 + k].sigma, std::sqrt(5e-6), 1e-15);
    EXPECT_GT(std::abs((r2 - r1)[k] - delta[k]), 1e-4);  // the naive difference would be wrong
  }
}

TEST(JackknifeTable, IsTheLeaveOneOutSpreadScaledByNMinusOneOverN) {
  const Eigen::Vector3d r(0.1, 0.2, 0.3);
  const Result full = Make(600.0, 0.2, r, 1e-3);
  std::vector<Result> runs;
  const double d[4] = {0.1, 0.2, 0.3, 0.4};
  for (double x : d)
    runs.push_back(
        Make(600.0 + x, 0.2, LogQ(Eigen::Quaterniond(ExpQ(Eigen::Vector3d(0, 0, 1e-3 * x)) * ExpQ(r))), 1e-3));
  runs.push_back(Result());  // a failed run: left out
  const std::vector<JackknifeRow> rows = JackknifeTable(full, runs);
  ASSERT_EQ(rows.size(), 4u);
  // mean 0.25, sum of squares 0.05, sqrt(3/4 * 0.05) = 0.19365
  EXPECT_NEAR(rows[0].jackknife_sigma, std::sqrt(0.75 * 0.05), 1e-12);
  EXPECT_NEAR(rows[0].ratio, std::sqrt(0.75 * 0.05) / 0.2, 1e-12);
  EXPECT_EQ(rows[0].runs, 4);
  EXPECT_NEAR(rows[1].jackknife_sigma, 0.0, 1e-12);  // the rotation varies about z only
  EXPECT_NEAR(rows[3].jackknife_sigma, 1e-3 * std::sqrt(0.75 * 0.05), 1e-12);
}

TEST(SolveWithConfig, ChoosesTheProblemAsSolveDoesByTheConfigurationsFormat) {
  const std::string c = std::string(RIGCAL_SOURCE_DIR) + "/configs/";
  EXPECT_EQ(ProblemKindOf(c + "joint.yaml"), ProblemKind::kJoint);
  EXPECT_EQ(ProblemKindOf(c + "camera_imu.yaml"), ProblemKind::kJoint);
  EXPECT_EQ(ProblemKindOf(c + "camera_only.yaml"), ProblemKind::kStatic);
  EXPECT_EQ(ProblemKindOf(c + "hand_eye.yaml"), ProblemKind::kStatic);
  EXPECT_EQ(ProblemKindOf(c + "pose_only.yaml"), ProblemKind::kPoseOnly);
  EXPECT_EQ(ProblemKindOf(c + "pose_pairs.yaml"), ProblemKind::kPosePairs);
  EXPECT_EQ(ProblemKindOf(""), ProblemKind::kJoint);  // the built-in joint defaults
  EXPECT_EQ(EffectiveConfigFile(c + "hand_eye.yaml", Dataset()), c + "hand_eye.yaml");
}

}  // namespace
}  // namespace rigcal
