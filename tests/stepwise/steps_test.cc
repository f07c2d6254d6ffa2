// The steps of the stepwise protocol on synthetic data with a known answer.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/models/camera.h"
#include "rigcal/stepwise/filter.h"
#include "rigcal/stepwise/steps.h"

namespace rigcal {
namespace stepwise {
namespace {

constexpr double kDeg = M_PI / 180.0;

int64_t Ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

std::vector<CalibrationMark> Marks(const Pose& T_base_target, const Eigen::Vector2d& noise_a = Eigen::Vector2d::Zero(),
                                   const Eigen::Vector2d& noise_b = Eigen::Vector2d::Zero()) {
  std::vector<CalibrationMark> m(2);
  m[0].name = "A";
  m[0].point_in_target = Eigen::Vector3d(-0.05, -0.05, 0.0);
  m[1].name = "B";
  m[1].point_in_target = Eigen::Vector3d(0.55, -0.05, 0.0);
  m[0].measured_in_base = T_base_target * m[0].point_in_target;
  m[1].measured_in_base = T_base_target * m[1].point_in_target;
  m[0].measured_in_base.head<2>() += noise_a;
  m[1].measured_in_base.head<2>() += noise_b;
  return m;
}

TEST(TargetFromMarks, IsExactWithNoiseFreeMarks) {
  const Pose T_true = Pose::FromRotVec(Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d(0.6, 0.1, 0.0));
  const auto r = TargetFromMarks(Marks(T_true), 0.01, {});
  EXPECT_NEAR((r.T_base_target.p - T_true.p).norm(), 0.0, 1e-12);
  EXPECT_NEAR(RotationErrorLeft(T_true.q, r.T_base_target.q).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.yaw, 0.3, 1e-12);
  EXPECT_THROW(TargetFromMarks({}, 0.01, {}, "p.yaml"), InputError);
}

TEST(TargetFromMarks, FirstOrderSigmaMatchesMonteCarlo) {
  const Pose T_true = Pose::FromRotVec(Eigen::Vector3d(0, 0, -1.1), Eigen::Vector3d(0.7, -0.2, 0.0));
  const double sigma = 0.01;
  const auto nominal = TargetFromMarks(Marks(T_true), sigma, {});
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, sigma);
  const int kRuns = 4000;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (int i = 0; i < kRuns; ++i) {
    const auto r = TargetFromMarks(Marks(T_true, {n(rng), n(rng)}, {n(rng), n(rng)}), sigma, {});
    const Eigen::Vector3d d(r.T_base_target.p.x() - T_true.p.x(), r.T_base_target.p.y() - T_true.p.y(),
                            r.yaw - (-1.1));
    c += d * d.transpose() / kRuns;
  }
  for (int k = 0; k < 3; ++k) {
    // 4000 samples: the std estimate is good to ~1.1 %; allow 6 %.
    EXPECT_NEAR(std::sqrt(c(k, k)) / std::sqrt(nominal.cov_xy_yaw(k, k)), 1.0, 0.06) << k;
  }
  // Marks 0.6 m apart at 1 cm: yaw sigma = sqrt(2) sigma / 0.6.
  EXPECT_NEAR(std::sqrt(nominal.cov_xy_yaw(2, 2)), std::sqrt(2.0) * sigma / 0.6, 1e-6);
}

// A windowed sine a(t) = P sin(w (t - t0)) on [t0, t0 + 1/f], zero elsewhere. Its |a| first exceeds
// fraction * P at t0 + asin(fraction) / w and last at t_end - asin(fraction) / w; the zero-phase
// filter smooths the onset kink (which can only make the crossing earlier, never before t0 for a
// signal that needs 0.13 s to reach the threshold) and keeps |a| symmetric about the centre.
TEST(DetectBurst, FindsWindowedSineStartWithinPredictedDelay) {
  const double fs = 200.0, f = 0.25, w = 2 * M_PI * f, A = 0.2, P = A * w * w, t0 = 3.0, T = 1.0 / f;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<double> t, s;
  for (int i = 0; i < 12 * fs; ++i) {
    const double ti = i / fs;
    t.push_back(ti);
    s.push_back((ti >= t0 && ti <= t0 + T ? P * std::sin(w * (ti - t0)) : 0.0) + 9.81 * 0.01 + noise(rng));
  }
  const auto sos = DesignButterworthLowPass(4, 1.0, fs);
  const auto fsig = FiltFilt(sos, 4, s);
  const double fraction = 0.2;
  const double delay = std::asin(fraction) / w;  // 0.128 s
  const auto d = DetectBurst(t, fsig, fraction * P, 0.5, 1.0);
  ASSERT_TRUE(d.found);
  EXPECT_GE(d.start, t0 - 0.005);
  EXPECT_LE(d.start, t0 + delay + 0.005);
  EXPECT_LE(d.end, t0 + T + 0.005);
  EXPECT_GE(d.end, t0 + T - delay - 0.005);
  EXPECT_NEAR(0.5 * (d.start + d.end), t0 + 0.5 * T, 0.003);
  EXPECT_NEAR(d.baseline, 0.0981, 0.005);
  // Unfiltered, noise-free: the crossing is at the predicted delay itself.
  std::vector<double> clean;
  for (double ti : t) clean.push_back(ti >= t0 && ti <= t0 + T ? P * std::sin(w * (ti - t0)) : 0.0);
  const auto dc = DetectBurst(t, clean, fraction * P, 0.5, 1.0);
  ASSERT_TRUE(dc.found);
  EXPECT_NEAR(dc.start, t0 + delay, 1e-4);
  EXPECT_NEAR(dc.end, t0 + T - delay, 1e-4);
}

TEST(DetectBurst, IgnoresExcursionsShorterThanTheMinimumLobe) {
  // A 50 ms excursion (a filter-ringing lobe or a spike) at t = 1.5 s, the burst from 3 s to 7 s.
  std::vector<double> t, s;
  for (int i = 0; i < 1000; ++i) {
    const double ti = i * 0.01;
    t.push_back(ti);
    s.push_back((ti >= 1.5 && ti < 1.55 ? 0.2 : 0.0) + (ti >= 3.0 && ti <= 7.0 ? std::sin(M_PI * (ti - 3.0) / 4.0) : 0.0));
  }
  const auto guarded = DetectBurst(t, s, 0.1, 0.5, 1.0, 0.25);
  ASSERT_TRUE(guarded.found);
  EXPECT_NEAR(guarded.start, 3.0 + 4.0 / M_PI * std::asin(0.1), 0.01);
  EXPECT_NEAR(guarded.end, 7.0 - 4.0 / M_PI * std::asin(0.1), 0.01);
  const auto unguarded = DetectBurst(t, s, 0.1, 0.5, 1.0, 0.0);
  ASSERT_TRUE(unguarded.found);
  EXPECT_NEAR(unguarded.start, 1.5, 0.01);
  EXPECT_NEAR(unguarded.end, 1.55, 0.01);  // followed by > 1 s of quiet: a burst of its own
}

TEST(DetectBurst, RejectsARecordThatDoesNotStartStill) {
  std::vector<double> t, s;
  for (int i = 0; i < 1000; ++i) {
    t.push_back(i * 0.01);
    s.push_back(std::sin(i * 0.01 * 3));
  }
  EXPECT_FALSE(DetectBurst(t, s, 0.1, 0.5, 1.0).found);
}

// A dataset with the time-sync prefix: robot from t_robot = 0 (its clock), IMU from 1 s earlier on
// the PC clock, t_pc = t_robot - offset; tool axes = base axes, IMU axes = tool axes.
Dataset TimeSyncDataset(double offset, double accel_noise) {
  Dataset d;
  d.protocol.push_back({"time_sync", "x", 0.0, 4.0, 0.25, 0.2});
  d.protocol.push_back({"still", "", 4.0, 2.0, 0.0, 0.0});
  const double w = 2 * M_PI * 0.25, P = 0.2 * w * w;
  for (int i = 0; i <= 800; ++i) d.robot.push_back({Ns(i * 0.01), Pose()});
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, accel_noise);
  for (int i = 0; i < 1800; ++i) {
    const double tr = -1.0 + i / 200.0;  // robot time of the sample
    ImuSample s;
    s.stamp_ns = Ns(tr - offset);
    const double a = tr >= 0 && tr <= 4.0 ? -P * std::sin(w * tr) : 0.0;
    s.accel = Eigen::Vector3d(a + n(rng), n(rng), 9.81 + n(rng));
    d.imu.push_back(s);
  }
  return d;
}

TEST(ClockOffset, RecoversTheOffsetOfASymmetricSine) {
  const double offset = 3.41702;
  const Dataset d = TimeSyncDataset(offset, 0.02);
  const auto r = EstimateClockOffset(d, Eigen::Matrix3d::Identity(), {});
  // Start and end detection delays cancel for a shape symmetric in |a|.
  EXPECT_NEAR(r.offset, offset, 2e-3);
  const double delay = std::asin(0.2) / (2 * M_PI * 0.25);
  EXPECT_GT(r.offset_start, offset - delay - 0.005);
  EXPECT_LT(r.offset_start, offset + 0.005);
  EXPECT_NEAR(r.threshold, 0.2 * 0.2 * std::pow(2 * M_PI * 0.25, 2), 1e-12);
  // Noise-only sigma: filtered noise (~2 mm/s^2) over a slope of ~0.76 m/s^3, from 0.5 s of baseline.
  EXPECT_GT(r.sigma, 0.0);
  EXPECT_LT(r.sigma, 0.01);
}

TEST(ClockOffset, FailsWhenTheSineIsMissing) {
  Dataset d = TimeSyncDataset(1.0, 0.001);
  for (auto& s : d.imu) s.accel.x() = 0.0;
  EXPECT_THROW(EstimateClockOffset(d, Eigen::Matrix3d::Identity(), {}), SolveError);
  d.protocol.clear();
  EXPECT_THROW(EstimateClockOffset(d, Eigen::Matrix3d::Identity(), {}), InputError);
}

// Six 10 s single-axis segments (0.25 Hz sines) seen by an IMU whose axes are R_tool_imu_true.
Dataset AxesDataset(const Eigen::Matrix3d& R_tool_imu, double offset) {
  Dataset d;
  const std::vector<std::string> axes = {"x", "y", "z", "roll", "pitch", "yaw"};
  for (size_t k = 0; k < axes.size(); ++k) d.protocol.push_back({"axis", axes[k], 10.0 * k, 10.0, 0.25, 0.2});
  d.robot.push_back({0, Pose()});
  d.robot.push_back({Ns(60.0), Pose()});
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 0.01);
  const double w = 2 * M_PI * 0.25;
  for (int i = 0; i < 6000; ++i) {
    const double tr = i / 100.0;
    const int k = static_cast<int>(tr / 10.0);
    ImuSample s;
    s.stamp_ns = Ns(tr - offset);
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(k % 3);
    const Eigen::Vector3d g_tool(0, 0, 9.81);
    s.accel = R_tool_imu.transpose() * (g_tool + (k < 3 ? Eigen::Vector3d(e * 0.5 * std::sin(w * tr)) : Eigen::Vector3d::Zero()));
    s.gyro = R_tool_imu.transpose() * (k >= 3 ? Eigen::Vector3d(e * 0.2 * w * std::cos(w * tr)) : Eigen::Vector3d::Zero());
    for (int j = 0; j < 3; ++j) {
      s.accel[j] += n(rng);
      s.gyro[j] += 0.1 * n(rng);
    }
    d.imu.push_back(s);
  }
  return d;
}

TEST(ImuAxes, ApplyRecoversATwoDegreeRotation) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  const Eigen::Matrix3d R_true = ExpR<double>(axis * 2.0 * kDeg);
  const Dataset d = AxesDataset(R_true, 2.0);
  ImuAxesOptions o;
  o.rule = "apply";
  const auto r = EstimateImuAxes(d, 2.0, o);
  ASSERT_EQ(r.axes.size(), 6u);
  EXPECT_TRUE(r.corrected);
  EXPECT_FALSE(r.within_tolerance);
  // Noise 0.01 m/s^2 against a 0.5 m/s^2 sine over ~800 samples: ~0.05 deg per axis.
  EXPECT_LT(LogR(r.R_tool_imu * R_true.transpose()).norm(), 0.1 * kDeg);
  for (const auto& a : r.axes) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit((a.axis == "x" || a.axis == "roll") ? 0
                                                    : (a.axis == "y" || a.axis == "pitch") ? 1 : 2);
    const double expected = std::acos(std::abs((R_true.transpose() * e).dot(e)));
    EXPECT_NEAR(a.angle, expected, 0.1 * kDeg) << a.axis;
    EXPECT_GT(a.linearity, 0.99);
  }
  // The seed's rule (default) makes no correction, even at 2 deg; the result is the nominal orientation.
  o.rule = "seed_rule";
  const auto n = EstimateImuAxes(d, 2.0, o);
  EXPECT_FALSE(n.corrected);
  EXPECT_LT(LogR(n.R_tool_imu).norm(), 1e-12);
  // The conditional rule takes the fitted rotation beyond 1 % (sin 2 deg = 0.035).
  o.rule = "apply_beyond_tolerance";
  EXPECT_TRUE(EstimateImuAxes(d, 2.0, o).corrected);
}

TEST(ImuAxes, AxesWithinOnePercentAreNotCorrectedEvenByTheConditionalRule) {
  const Eigen::Matrix3d R_true = ExpR<double>(Eigen::Vector3d(0.3, -0.2, 0.25).normalized() * 0.4 * kDeg);
  const Dataset d = AxesDataset(R_true, -1.5);
  ImuAxesOptions o;
  o.rule = "apply_beyond_tolerance";
  const auto r = EstimateImuAxes(d, -1.5, o);
  ASSERT_EQ(r.axes.size(), 6u);
  EXPECT_TRUE(r.within_tolerance);
  EXPECT_FALSE(r.corrected);
  EXPECT_LT(LogR(r.R_tool_imu).norm(), 1e-12);
  // The fit still sees the 0.4 deg rotation.
  EXPECT_LT(LogR(r.R_tool_imu_fit * R_true.transpose()).norm(), 0.1 * kDeg);
}

// Smooth robot motion at 100 Hz (robot clock from 0), images at 10 Hz on robot samples.
struct HandEyeScene {
  std::vector<RobotPose> robot;
  std::vector<ImagePose> images;
  Pose T_tool_cam = Pose::FromRotVec(Eigen::Vector3d(0.05, -0.03, 1.5), Eigen::Vector3d(0.02, -0.01, 0.08));
  Pose T_base_target = Pose::FromRotVec(Eigen::Vector3d(0.0, 0.0, 0.4), Eigen::Vector3d(0.8, 0.1, 0.0));
};

HandEyeScene MakeHandEyeScene(double offset) {
  HandEyeScene s;
  for (int i = 0; i <= 2000; ++i) {
    const double t = i * 0.01;
    const Eigen::Vector3d rv(M_PI + 0.3 * std::sin(0.5 * t), 0.25 * std::sin(0.7 * t + 1), 0.4 * std::sin(0.3 * t));
    const Eigen::Vector3d p(0.7 + 0.1 * std::sin(0.4 * t), 0.1 * std::cos(0.6 * t), 0.6 + 0.05 * std::sin(t));
    s.robot.push_back({Ns(t), Pose::FromRotVec(rv, p)});
    if (i % 10 == 0) {
      ImagePose im;
      im.image = s.images.size();
      im.t_pc = t - offset;
      im.T_cam_target = (s.robot.back().T_base_tool * s.T_tool_cam).Inverse() * s.T_base_target;
      s.images.push_back(im);
    }
  }
  return s;
}

TEST(HandEye, SeedAverageRecoversToolCamWithExactTargetPose) {
  const double offset = 2.5;
  const HandEyeScene s = MakeHandEyeScene(offset);
  const auto r = EstimateToolCam(s.robot, s.images, s.T_base_target, offset, {});
  EXPECT_GT(r.images_used, 150);
  EXPECT_LT((r.T_tool_cam.p - s.T_tool_cam.p).norm(), 1e-6);
  EXPECT_LT(RotationErrorLeft(s.T_tool_cam.q, r.T_tool_cam.q).norm(), 1e-6);
  ASSERT_TRUE(r.cov_t && r.cov_r);
  EXPECT_LT(r.cov_t->trace(), 1e-12);
  // A wrong target pose biases the result: 1 cm of target error -> about 1 cm in T_tool_cam.
  Pose wrong = s.T_base_target;
  wrong.p.x() += 0.01;
  const auto rw = EstimateToolCam(s.robot, s.images, wrong, offset, {});
  EXPECT_GT((rw.T_tool_cam.p - s.T_tool_cam.p).norm(), 0.005);
  EXPECT_GT(rw.spread_t, 1e-4);
}

TEST(HandEye, ParkRecoversToolCamWithoutTheTargetPose) {
  const double offset = -0.7;
  const HandEyeScene s = MakeHandEyeScene(offset);
  HandEyeOptions o;
  o.method = "calibrate_hand_eye";
  const auto r = EstimateToolCam(s.robot, s.images, Pose(), offset, o);
  EXPECT_LT((r.T_tool_cam.p - s.T_tool_cam.p).norm(), 1e-5);
  EXPECT_LT(RotationErrorLeft(s.T_tool_cam.q, r.T_tool_cam.q).norm(), 1e-5);
  EXPECT_FALSE(r.cov_t.has_value());
}

// Camera k in camera 0 from the images both took: exact poses give T_cam0_camk exactly; per-image perturbations
// of known spread give their mean and the sample std / sqrt(n) sigma; images of camera k at stamps camera 0 has no
// pose for are left out; fewer than 2 shared images fail.
TEST(CameraInCamera0, AveragesThePerImagePosesOfTheSharedStamps) {
  const Pose T_0k = Pose::FromRotVec(Eigen::Vector3d(0.01, -0.03, 0.02), Eigen::Vector3d(0.12, 0.002, -0.001));
  std::vector<ImageObs> im0, imk;
  std::vector<ImagePose> p0, pk;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d dt_sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < 50; ++i) {
    ImageObs o;
    o.stamp_ns = 1000000000LL * i;
    im0.push_back(o);
    imk.push_back(o);
    const Pose T_0t = Pose::FromRotVec(Eigen::Vector3d(0.2 * std::sin(i), 0.1, 0.3 * std::cos(i)),
                                       Eigen::Vector3d(0.05 * i / 50.0, -0.02, 0.8));
    ImagePose a;
    a.image = i;
    a.T_cam_target = T_0t;
    p0.push_back(a);
    // Camera k's pose with a translation error of 1 mm per axis (in camera 0's frame after the composition).
    const Eigen::Vector3d dt(1e-3 * n(rng), 1e-3 * n(rng), 1e-3 * n(rng));
    dt_sum += dt;
    const Pose T_0k_i(T_0k.q, T_0k.p + dt);
    ImagePose b;
    b.image = i;
    b.T_cam_target = T_0k_i.Inverse() * T_0t;
    pk.push_back(b);
  }
  // A camera-k image at a stamp camera 0 has no pose for: left out.
  ImageObs lone;
  lone.stamp_ns = 999;
  imk.push_back(lone);
  ImagePose c;
  c.image = imk.size() - 1;
  c.T_cam_target = Pose::FromRotVec(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(5, 5, 5));
  pk.push_back(c);
  const CameraInCamera0Result r = EstimateCameraInCamera0(p0, im0, pk, imk);
  EXPECT_EQ(r.images_used, 50);
  EXPECT_LT((r.T_cam0_cam.T.p - (T_0k.p + dt_sum / 50.0)).norm(), 1e-12);
  EXPECT_LT(RotationErrorLeft(T_0k.q, r.T_cam0_cam.T.q).norm(), 1e-12);
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(std::sqrt(r.T_cam0_cam.cov_t(a, a)), 1e-3 / std::sqrt(50.0), 0.35e-3 / std::sqrt(50.0));
  EXPECT_LT(r.T_cam0_cam.cov_r.norm(), 1e-20);
  EXPECT_THROW(EstimateCameraInCamera0(p0, im0, {pk.back()}, imk), SolveError);
}

TEST(HandEye, AverageRotationsIsTheChordalMean) {
  const Eigen::Quaterniond c = ExpQ<double>(Eigen::Vector3d(0.3, -1.0, 2.0));
  std::vector<Eigen::Quaterniond> q;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[i] = 0.05;
    q.push_back(ExpQ<double>(d) * c);
    Eigen::Quaterniond m = ExpQ<double>(Eigen::Vector3d(-d)) * c;
    m.coeffs() = -m.coeffs();  // the sign of a quaternion does not matter
    q.push_back(m);
  }
  EXPECT_LT(RotationErrorLeft(c, AverageRotations(q)).norm(), 1e-9);
}

// Zhang's method on synthetic corners of a 9 x 6 checkerboard, 25 views.
Eigen::Quaterniond LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& at, const Eigen::Vector3d& up_hint) {
  const Eigen::Vector3d z = (at - eye).normalized();
  const Eigen::Vector3d x = up_hint.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R_target_cam;
  R_target_cam << x, y, z;
  return Eigen::Quaterniond(R_target_cam);
}

TEST(Zhang, RecoversIntrinsicsFromSyntheticCorners) {
  Dataset d;
  d.camera.width = 1280;
  d.camera.height = 1024;
  d.target.rows = 6;
  d.target.cols = 9;
  d.target.square = 0.06;
  MakeCheckerboardPoints(&d.target);
  const double intr[9] = {600.0, 605.0, 641.0, 509.0, -0.2, 0.05, 1e-3, -5e-4, 0.0};
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 0.1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d centre(0.24, 0.15, 0.0);
  for (int v = 0; v < 25; ++v) {
    const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.35 * u(rng), 0.35 * u(rng), -(0.5 + 0.2 * u(rng) + 0.2));
    const Eigen::Vector3d at = centre + Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.0);
    const Pose T_target_cam(LookAt(eye, at, Eigen::Vector3d(u(rng) * 0.3, 1.0, 0.0)), eye);
    const Pose T_cam_target = T_target_cam.Inverse();
    ImageObs im;
    im.stamp_ns = Ns(v * 0.1);
    for (size_t j = 0; j < d.target.points.size(); ++j) {
      double uv[2];
      if (!Project(LensModel::kPinholeRadTan, intr, Eigen::Vector3d(T_cam_target * d.target.points[j]), uv)) continue;
      uv[0] += n(rng);
      uv[1] += n(rng);
      if (uv[0] < 0 || uv[1] < 0 || uv[0] > 1279 || uv[1] > 1023) continue;
      im.ids.push_back(static_cast<int>(j));
      im.uv.emplace_back(uv[0], uv[1]);
    }
    d.images.push_back(im);
  }
  const auto r = CalibrateZhang(d, {});
  EXPECT_GE(r.images_used.size(), 20u);
  EXPECT_NEAR(r.rms_px, 0.1 * std::sqrt(2.0), 0.02);  // OpenCV: RMS of the 2D error norm
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(r.sigma[k].has_value()) << k;
    EXPECT_LT(std::abs(r.intrinsics[k] - intr[k]), 5.0 * *r.sigma[k] + 1e-9) << IntrinsicName(LensModel::kPinholeRadTan, k);
  }
  EXPECT_NEAR(r.intrinsics[0], 600.0, 1.0);
  EXPECT_EQ(r.intrinsics[8], 0.0);
  EXPECT_FALSE(r.sigma[8].has_value());
  const auto poses = EstimateImagePoses(d, r.intrinsics, 12);
  EXPECT_EQ(poses.size(), d.images.size());
  for (const auto& p : poses) EXPECT_LT(p.rms_px, 0.3);
  d.camera.model = "equidistant";
  EXPECT_THROW(CalibrateZhang(d, {}), InputError);
}

}  // namespace
}  // namespace stepwise
}  // namespace rigcal
