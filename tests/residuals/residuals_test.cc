// Tests of the residuals (include/rigcal/residuals/): RobotPoseResidual,
// ImageResidual, ImuResidual, VectorPrior, RotationPrior.
//
// For each: (a) a known value: the residual is zero when the measurement is
// generated from the same parameters by the model written independently here
// (Pose algebra, PoseSpline::Evaluate / PoseAt, OpenCV's projectPoints, finite
// differences of the IMU's pose in time), and a hand-checked nonzero case;
// (b) the Jacobian by ceres::GradientChecker (LeftQuaternionManifold on the
// quaternion blocks) and, for the clock block (offset, drift, camera_latency),
// an explicit central difference of the cost function's own Evaluate;
// (c) the robust loss acts per corner / per triad.
#include <ceres/cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>
#include <vector>

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/residuals/bias_walk.h"
#include "rigcal/models/camera.h"
#include "rigcal/models/spline.h"
#include "rigcal/residuals/clock.h"
#include "rigcal/residuals/camera_from_target.h"
#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/imu_residual.h"
#include "rigcal/residuals/manifolds.h"
#include "rigcal/residuals/prior_residual.h"
#include "rigcal/residuals/robot_pose_residual.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSegment = 2;        // segment the measurements fall in
constexpr double kGravity = 9.81;  // m/s^2
constexpr int kTrials = 4;

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::Vector3d RandomVector(std::mt19937* rng, double scale) {
  std::uniform_real_distribution<double> d(-scale, scale);
  return Eigen::Vector3d(d(*rng), d(*rng), d(*rng));
}
double Uniform(std::mt19937* rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(*rng); }
Eigen::Matrix3d RandomMatrix(std::mt19937* rng, double scale) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = Uniform(rng, -scale, scale);
  return m;
}
Eigen::Vector4d ToArray(const Eigen::Quaterniond& q) { return Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()); }

const LeftQuaternionManifold kQuaternionManifold;

// Parameter blocks of one cost function, with the manifold of each.
struct Blocks {
  std::vector<std::vector<double>> values;
  std::vector<bool> quaternion;

  int Add(const double* data, int size, bool is_quaternion = false) {
    values.emplace_back(data, data + size);
    quaternion.push_back(is_quaternion);
    return static_cast<int>(values.size()) - 1;
  }
  int AddQ(const Eigen::Quaterniond& q) { return Add(ToArray(q).data(), 4, true); }
  int AddV(const Eigen::VectorXd& v) { return Add(v.data(), static_cast<int>(v.size())); }
  std::vector<double*> Pointers() {
    std::vector<double*> out;
    for (auto& v : values) out.push_back(v.data());
    return out;
  }
  std::vector<const ceres::Manifold*> Manifolds() const {
    std::vector<const ceres::Manifold*> out;
    for (bool q : quaternion) out.push_back(q ? &kQuaternionManifold : nullptr);
    return out;
  }
};

// Residuals (and optionally ambient Jacobians) of a cost function.
Eigen::VectorXd Evaluate(const ceres::CostFunction& cf, Blocks* blocks, std::vector<RowMatrix>* jacobians = nullptr) {
  Eigen::VectorXd r(cf.num_residuals());
  std::vector<double*> params = blocks->Pointers();
  std::vector<double*> jac_ptrs;
  if (jacobians) {
    jacobians->clear();
    for (int size : cf.parameter_block_sizes()) jacobians->emplace_back(cf.num_residuals(), size);
    for (auto& j : *jacobians) jac_ptrs.push_back(j.data());
  }
  EXPECT_TRUE(cf.Evaluate(params.data(), r.data(), jacobians ? jac_ptrs.data() : nullptr));
  return r;
}

// Jacobians against Ceres' numeric differentiation (GradientChecker), in the
// tangent spaces. GradientChecker's own verdict compares entry by entry with a
// purely relative tolerance, which fails on entries that are zero up to the
// numeric noise (e.g. d r / d k3 ~ 1e-7 near the image centre, numeric error
// ~1e-10); the criterion here is |J - J_num| <= tol (1 + |J_num|) per entry,
// in whitened residual units per parameter unit.
void ExpectGradientCheckerPasses(const ceres::CostFunction& cf, Blocks* blocks, double tol = 1e-6) {
  const std::vector<const ceres::Manifold*> manifolds = blocks->Manifolds();
  // Ridders starts from 2^5 x max(relative step x |x|, relative step) (about
  // 0.3 with the default 1e-2): far too large for quaternion coefficients and
  // for the clock, where 0.3 of drift x 10 s moves the sample out of its
  // segment (the target then falls behind the camera).
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = 1e-6;
  ceres::GradientChecker checker(&cf, &manifolds, options);
  ceres::GradientChecker::ProbeResults results;
  std::vector<double*> params = blocks->Pointers();
  checker.Probe(params.data(), tol, &results);
  ASSERT_TRUE(results.return_value) << results.error_log;
  ASSERT_EQ(results.local_jacobians.size(), blocks->values.size());
  for (size_t k = 0; k < results.local_jacobians.size(); ++k) {
    const ceres::Matrix& J = results.local_jacobians[k];
    const ceres::Matrix& N = results.local_numeric_jacobians[k];
    const double worst = ((J - N).array().abs() / (1.0 + N.array().abs())).maxCoeff();
    EXPECT_LT(worst, tol) << "block " << k << "\nuser\n" << J << "\nnumeric\n" << N;
  }
}

// The Jacobians in the tangent spaces against plain central differences of
// Evaluate (Plus(x, +-h e_k) on quaternion blocks), as a second opinion that
// does not depend on GradientChecker's Ridders extrapolation.
// skip_block: the clock block, checked with its own steps below. step: the
// relative step, chosen per residual between truncation (steep whitened IMU
// residuals) and round-off (pixel residuals of magnitude ~1e3 before the
// subtraction of the measurement).
void ExpectTangentCentralDifferences(const ceres::CostFunction& cf, Blocks* blocks, double tol, int skip_block,
                                     double step) {
  std::vector<RowMatrix> jac;
  Evaluate(cf, blocks, &jac);
  for (size_t k = 0; k < blocks->values.size(); ++k) {
    if (static_cast<int>(k) == skip_block) continue;
    const int n = static_cast<int>(blocks->values[k].size());
    const int m = blocks->quaternion[k] ? 3 : n;
    RowMatrix local = jac[k];
    if (blocks->quaternion[k]) {
      Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jac;
      kQuaternionManifold.PlusJacobian(blocks->values[k].data(), plus_jac.data());
      local = jac[k] * plus_jac;
    }
    for (int d = 0; d < m; ++d) {
      const double h = step * std::max(1.0, blocks->quaternion[k] ? 0.0 : std::abs(blocks->values[k][d]));
      Blocks plus = *blocks, minus = *blocks;
      if (blocks->quaternion[k]) {
        Eigen::Vector3d e = Eigen::Vector3d::Zero();
        e[d] = h;
        kQuaternionManifold.Plus(blocks->values[k].data(), e.data(), plus.values[k].data());
        e[d] = -h;
        kQuaternionManifold.Plus(blocks->values[k].data(), e.data(), minus.values[k].data());
      } else {
        plus.values[k][d] += h;
        minus.values[k][d] -= h;
      }
      const Eigen::VectorXd fd = (Evaluate(cf, &plus) - Evaluate(cf, &minus)) / (2 * h);
      EXPECT_LT((local.col(d) - fd).norm(), tol * (1.0 + fd.norm()))
          << "block " << k << " dir " << d << "\nJ  " << local.col(d).transpose() << "\nfd " << fd.transpose();
    }
  }
}

// d residual / d clock[k] by central differences of Evaluate, against the
// cost function's Jacobian column. Returns the analytic Jacobian (n x 3).
RowMatrix ExpectClockDerivativeMatchesCentralDifferences(const ceres::CostFunction& cf, Blocks* blocks,
                                                         int clock_block) {
  std::vector<RowMatrix> jac;
  Evaluate(cf, blocks, &jac);
  const RowMatrix J = jac[clock_block];
  EXPECT_EQ(J.cols(), 3);
  // offset (s), drift (1), latency (s); a drift step moves the time by step x t (~10 s).
  const double steps[3] = {1e-7, 1e-9, 1e-7};
  for (int k = 0; k < 3; ++k) {
    Blocks plus = *blocks, minus = *blocks;
    plus.values[clock_block][k] += steps[k];
    minus.values[clock_block][k] -= steps[k];
    const Eigen::VectorXd fd = (Evaluate(cf, &plus) - Evaluate(cf, &minus)) / (2 * steps[k]);
    EXPECT_LT((J.col(k) - fd).norm(), 1e-6 * (1.0 + fd.norm())) << "clock[" << k << "]\nJ  " << J.col(k).transpose()
                                                                 << "\nfd " << fd.transpose();
  }
  return J;
}

// ---------------------------------------------------------------- scene

// A trajectory seen by a camera looking at the target from about 0.6 m, with
// random extrinsics, intrinsics and clock.
struct Scene {
  PoseSpline spline;
  Pose T_tool_cam, T_base_target, T_cam_imu;
  LensModel lens = LensModel::kPinholeRadTan;
  double intr[kNumIntrinsics];
  double clock[3];  // offset (s), drift (1), latency (s)
  std::vector<Eigen::Vector3d> points;  // target corners, z = 0
  // IMU
  Eigen::Matrix3d M_g, M_a;
  Eigen::Vector3d b_g, b_a;
  double tilt[2];

  // PC stamp of an event at robot time t_robot (inverse of the clock model):
  // t_robot = t_true (1 + drift) + offset, t_true = t_pc - latency (camera only).
  double PcStamp(double t_robot, bool camera) const {
    return (t_robot - clock[0]) / (1.0 + clock[1]) + (camera ? clock[2] : 0.0);
  }
  double RobotTimeOf(double t_pc, bool camera) const {
    const double t_true = camera ? t_pc - clock[2] : t_pc;
    return t_true * (1.0 + clock[1]) + clock[0];
  }
  double SegmentStart() const { return spline.t0 + kSegment * spline.dt; }
};

Scene MakeScene(std::mt19937* rng, LensModel lens) {
  Scene s;
  s.lens = lens;
  const Eigen::Vector3d tilt_yaw(Uniform(rng, -0.05, 0.05), Uniform(rng, -0.05, 0.05), Uniform(rng, -kPi, kPi));
  s.T_base_target = Pose(ExpQ(tilt_yaw),
                         Eigen::Vector3d(0.6, 0.1, 0.0) + RandomVector(rng, 0.1));
  s.T_tool_cam = Pose(ExpQ(RandomVector(rng, 0.3)), Eigen::Vector3d(0.05, -0.02, 0.1) + RandomVector(rng, 0.02));
  s.T_cam_imu = Pose(ExpQ(Eigen::Vector3d(Eigen::Vector3d(0, 0, kPi / 2) + RandomVector(rng, 0.05))),
                     Eigen::Vector3d(0.01, -0.005, 0.12) + RandomVector(rng, 0.005));
  // Camera over the target looking along the target's +z; knots scattered around it.
  const Pose T_target_cam0(ExpQ(RandomVector(rng, 0.1)), Eigen::Vector3d(0.12, 0.08, -0.6));
  const Pose T_base_cam0 = s.T_base_target * T_target_cam0;
  s.spline.t0 = 10.0;
  s.spline.dt = 0.1;
  for (int k = 0; k < 8; ++k) {
    const Pose jitter(ExpQ(RandomVector(rng, 0.05)), RandomVector(rng, 0.03));
    const Pose T_base_tool = T_base_cam0 * jitter * s.T_tool_cam.Inverse();
    s.spline.q.push_back(ToArray(T_base_tool.q));
    s.spline.p.push_back(T_base_tool.p);
  }
  if (lens == LensModel::kPinholeRadTan) {
    const double v[kNumIntrinsics] = {500 + Uniform(rng, -50, 50), 500 + Uniform(rng, -50, 50),
                                      320 + Uniform(rng, -10, 10), 240 + Uniform(rng, -10, 10),
                                      Uniform(rng, -0.2, 0.2),     Uniform(rng, -0.05, 0.05),
                                      Uniform(rng, -1e-3, 1e-3),   Uniform(rng, -1e-3, 1e-3),
                                      Uniform(rng, -0.01, 0.01)};
    std::copy(v, v + kNumIntrinsics, s.intr);
  } else {
    const double v[kNumIntrinsics] = {300 + Uniform(rng, -30, 30), 300 + Uniform(rng, -30, 30),
                                      640 + Uniform(rng, -10, 10), 480 + Uniform(rng, -10, 10),
                                      Uniform(rng, -0.05, 0.05),   Uniform(rng, -0.01, 0.01),
                                      Uniform(rng, -0.005, 0.005), Uniform(rng, -0.001, 0.001),
                                      0.0};
    std::copy(v, v + kNumIntrinsics, s.intr);
  }
  s.clock[0] = Uniform(rng, -5.0, 5.0);
  s.clock[1] = Uniform(rng, -2e-4, 2e-4);
  s.clock[2] = Uniform(rng, 0.0, 0.03);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 6; ++c) s.points.emplace_back(0.04 * c, 0.04 * r, 0.0);
  s.M_g = Eigen::Matrix3d::Identity() + RandomMatrix(rng, 0.01);
  s.M_a = (Eigen::Matrix3d::Identity() + RandomMatrix(rng, 0.01)).triangularView<Eigen::Lower>();
  s.b_g = RandomVector(rng, 0.01);
  s.b_a = RandomVector(rng, 0.1);
  s.tilt[0] = Uniform(rng, -0.03, 0.03);
  s.tilt[1] = Uniform(rng, -0.03, 0.03);
  return s;
}

// The spline knot blocks of segment kSegment: q0..q3, p0..p3.
void AddKnots(const Scene& s, Blocks* b) {
  for (int k = 0; k < 4; ++k) b->Add(s.spline.q[kSegment + k].data(), 4, true);
  for (int k = 0; k < 4; ++k) b->Add(s.spline.p[kSegment + k].data(), 3);
}

// ---------------------------------------------------------------- robot pose

TEST(RobotPoseResidual, ZeroForItsOwnPoseAndWhitenedForAKnownError) {
  std::mt19937 rng(61);
  for (int trial = 0; trial < kTrials; ++trial) {
    const Scene s = MakeScene(&rng, LensModel::kPinholeRadTan);
    const double u = Uniform(&rng, 0.0, 1.0), t_r = s.SegmentStart() + u * s.spline.dt;
    const Pose measured = s.spline.PoseAt(t_r);
    const double sr = 0.002, sp = 0.0005;
    Blocks b;
    AddKnots(s, &b);
    std::unique_ptr<ceres::CostFunction> cf(RobotPoseResidual::Create(measured, u, 1.0 / s.spline.dt, sr, sp));
    EXPECT_LT(Evaluate(*cf, &b).norm(), 1e-9);
    // R_meas = R Exp(-delta), p_meas = p - dp  =>  r = [delta / sr; dp / sp].
    const Eigen::Vector3d delta = RandomVector(&rng, 0.01), dp = RandomVector(&rng, 0.002);
    const Pose off(measured.q * ExpQ(Eigen::Vector3d(-delta)), measured.p - dp);
    std::unique_ptr<ceres::CostFunction> cf2(RobotPoseResidual::Create(off, u, 1.0 / s.spline.dt, sr, sp));
    const Eigen::VectorXd r = Evaluate(*cf2, &b);
    EXPECT_LT((r.head<3>() - delta / sr).norm(), 1e-8);
    EXPECT_LT((r.tail<3>() - dp / sp).norm(), 1e-8);
  }
}

TEST(RobotPoseResidual, KnotQuaternionSignDoesNotMatter) {
  std::mt19937 rng(62);
  const Scene s = MakeScene(&rng, LensModel::kPinholeRadTan);
  const Pose measured(s.spline.PoseAt(s.SegmentStart() + 0.03).q * ExpQ(Eigen::Vector3d(0.01, -0.02, 0.005)),
                      s.spline.PoseAt(s.SegmentStart() + 0.03).p);
  std::unique_ptr<ceres::CostFunction> cf(RobotPoseResidual::Create(measured, 0.3, 1.0 / s.spline.dt, 0.01, 0.01));
  Blocks b;
  AddKnots(s, &b);
  const Eigen::VectorXd r = Evaluate(*cf, &b);
  for (int k = 0; k < 4; ++k) {
    Blocks flipped = b;
    for (double& c : flipped.values[k]) c = -c;
    EXPECT_LT((Evaluate(*cf, &flipped) - r).norm(), 1e-12) << k;
  }
}

TEST(RobotPoseResidual, JacobiansPassGradientChecker) {
  std::mt19937 rng(63);
  for (int trial = 0; trial < kTrials; ++trial) {
    const Scene s = MakeScene(&rng, LensModel::kPinholeRadTan);
    const double u = Uniform(&rng, 0.0, 1.0);
    const Pose measured(s.spline.PoseAt(s.SegmentStart() + u * s.spline.dt).q * ExpQ(RandomVector(&rng, 0.05)),
                        s.spline.PoseAt(s.SegmentStart() + u * s.spline.dt).p + RandomVector(&rng, 0.01));
    std::unique_ptr<ceres::CostFunction> cf(RobotPoseResidual::Create(measured, u, 1.0 / s.spline.dt, 0.002, 0.001));
    Blocks b;
    AddKnots(s, &b);
    ExpectGradientCheckerPasses(*cf, &b);
    ExpectTangentCentralDifferences(*cf, &b, 1e-6, -1, 1e-6);
  }
}

TEST(RobotPoseResidual, RobustLossActsPerTriad) {
  // losses.robot: a rotation error of 10 sigma and a position error of 1 sigma; Huber at 3 sigma rescales only
  // the rotation triad, to |r|^2 = 2 c |r| - c^2, and the gradient check still passes with the loss.
  std::mt19937 rng(64);
  const Scene s = MakeScene(&rng, LensModel::kPinholeRadTan);
  const double u = 0.4, sr = 0.002, sp = 0.001;
  const Pose at = s.spline.PoseAt(s.SegmentStart() + u * s.spline.dt);
  const Eigen::Vector3d delta(10 * sr, 0, 0), dp(0, sp, 0);
  const Pose off(at.q * ExpQ(Eigen::Vector3d(-delta)), at.p - dp);
  const RobustLoss huber{LossType::kHuber, 3.0};
  std::unique_ptr<ceres::CostFunction> cf(RobotPoseResidual::Create(off, u, 1.0 / s.spline.dt, sr, sp, huber));
  Blocks b;
  AddKnots(s, &b);
  const Eigen::VectorXd r = Evaluate(*cf, &b);
  EXPECT_NEAR(r.head<3>().squaredNorm(), 2 * 3.0 * 10.0 - 9.0, 1e-6);
  EXPECT_NEAR(r.head<3>().normalized().x(), 1.0, 1e-9);
  EXPECT_LT((r.tail<3>() - dp / sp).norm(), 1e-8);
  ExpectGradientCheckerPasses(*cf, &b);
}

TEST(CameraFromTarget, MatchesThePoseAlgebraAndItsJetForm) {
  // T_cam_target = (T_base_tool T_tool_cam)^-1 T_base_target, checked against Pose's operators and on Jets.
  std::mt19937 rng(65);
  for (int trial = 0; trial < kTrials; ++trial) {
    const Pose bt(ExpQ(RandomVector(&rng, 1.0)), RandomVector(&rng, 1.0));
    const Pose tc(ExpQ(RandomVector(&rng, 1.0)), RandomVector(&rng, 0.1));
    const Pose bg(ExpQ(RandomVector(&rng, 1.0)), RandomVector(&rng, 1.0));
    const Pose ref = (bt * tc).Inverse() * bg;
    const Pose ct = CameraFromTarget(bt, tc, bg);
    EXPECT_LT(ct.q.angularDistance(ref.q), 1e-12);
    EXPECT_LT((ct.p - ref.p).norm(), 1e-12);
    using J = ceres::Jet<double, 3>;
    const Vec3<J> p_bg(J(bg.p.x(), 0), J(bg.p.y(), 1), J(bg.p.z(), 2));
    Quat<J> q_ct;
    Vec3<J> p_ct;
    CameraFromTarget<J>(bt.q.cast<J>(), bt.p.cast<J>(), tc.q.cast<J>(), tc.p.cast<J>(), bg.q.cast<J>(), p_bg, &q_ct,
                        &p_ct);
    // d p_ct / d p_base_target = R_cam_base = (R_bt R_tc)^T.
    const Eigen::Matrix3d R = (bt.q * tc.q).toRotationMatrix().transpose();
    for (int i = 0; i < 3; ++i) EXPECT_LT((p_ct[i].v - R.row(i).transpose()).norm(), 1e-12);
  }
}

// ---------------------------------------------------------------- image

// Corners predicted independently of the residual: clock model, Pose algebra,
// PoseSpline::PoseAt and OpenCV's projection.
std::vector<Eigen::Vector2d> PredictCornersIndependently(const Scene& s, double t_pc) {
  const double t_robot = s.RobotTimeOf(t_pc, true);
  const Pose T_cam_target = (s.spline.PoseAt(t_robot) * s.T_tool_cam).Inverse() * s.T_base_target;
  cv::Mat R;
  cv::eigen2cv(Eigen::Matrix3d(T_cam_target.R()), R);
  cv::Vec3d rvec;
  cv::Rodrigues(R, rvec);
  const cv::Vec3d tvec(T_cam_target.p.x(), T_cam_target.p.y(), T_cam_target.p.z());
  const cv::Matx33d K(s.intr[0], 0, s.intr[2], 0, s.intr[1], s.intr[3], 0, 0, 1);
  std::vector<cv::Point3d> obj;
  for (const auto& p : s.points) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> img;
  if (s.lens == LensModel::kPinholeRadTan) {
    cv::projectPoints(obj, rvec, tvec, K, std::vector<double>{s.intr[4], s.intr[5], s.intr[6], s.intr[7], s.intr[8]},
                      img);
  } else {
    cv::fisheye::projectPoints(obj, img, rvec, tvec, K, cv::Vec4d(s.intr[4], s.intr[5], s.intr[6], s.intr[7]));
  }
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : img) out.emplace_back(p.x, p.y);
  return out;
}

struct ImageCase {
  Scene scene;
  double t_pc;
  std::vector<Eigen::Vector2d> uv;  // exact predictions
};

ImageCase MakeImageCase(std::mt19937* rng, LensModel lens) {
  ImageCase c{MakeScene(rng, lens), 0.0, {}};
  const double t_robot = c.scene.SegmentStart() + Uniform(rng, 0.1, 0.9) * c.scene.spline.dt;
  c.t_pc = c.scene.PcStamp(t_robot, true);
  c.uv = PredictCornersIndependently(c.scene, c.t_pc);
  return c;
}

std::unique_ptr<ceres::CostFunction> MakeImageCost(const ImageCase& c, const std::vector<Eigen::Vector2d>& uv,
                                                   double sigma_px, RobustLoss loss) {
  const Scene& s = c.scene;
  return std::unique_ptr<ceres::CostFunction>(ImageResidual::Create(new ImageResidual(
      s.lens, s.points, uv, c.t_pc, s.SegmentStart(), 1.0 / s.spline.dt, sigma_px, loss)));
}

Blocks ImageBlocks(const Scene& s, int* clock_block) {
  Blocks b;
  AddKnots(s, &b);
  b.AddQ(s.T_tool_cam.q);
  b.AddV(s.T_tool_cam.p);
  b.AddQ(s.T_base_target.q);
  b.AddV(s.T_base_target.p);
  b.Add(s.intr, kNumIntrinsics);
  *clock_block = b.Add(s.clock, 3);
  return b;
}

TEST(ImageResidual, ZeroForCornersPredictedIndependentlyAndOnePixelGivesOneOverSigma) {
  std::mt19937 rng(71);
  for (LensModel lens : {LensModel::kPinholeRadTan, LensModel::kEquidistant}) {
    for (int trial = 0; trial < kTrials; ++trial) {
      const ImageCase c = MakeImageCase(&rng, lens);
      int clock_block = 0;
      Blocks b = ImageBlocks(c.scene, &clock_block);
      const double sigma = 0.4;
      auto cf = MakeImageCost(c, c.uv, sigma, RobustLoss{});
      ASSERT_EQ(cf->num_residuals(), 2 * static_cast<int>(c.scene.points.size()));
      const Eigen::VectorXd r0 = Evaluate(*cf, &b);
      EXPECT_LT(r0.cwiseAbs().maxCoeff(), 1e-8 / sigma) << LensModelName(lens);
      // A 1-px shift of one measured corner in u (and 2 px in v of another):
      // residual = (predicted - measured) / sigma.
      std::vector<Eigen::Vector2d> shifted = c.uv;
      shifted[5].x() += 1.0;
      shifted[11].y() -= 2.0;
      const Eigen::VectorXd r1 = Evaluate(*MakeImageCost(c, shifted, sigma, RobustLoss{}), &b);
      Eigen::VectorXd expected = r0;
      expected[10] -= 1.0 / sigma;
      expected[23] += 2.0 / sigma;
      EXPECT_LT((r1 - expected).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_NEAR(r1[10], -1.0 / sigma, 1e-8);
    }
  }
}

TEST(ImageResidual, JacobiansPassGradientCheckerIncludingClock) {
  std::mt19937 rng(72);
  for (LensModel lens : {LensModel::kPinholeRadTan, LensModel::kEquidistant}) {
    for (int trial = 0; trial < kTrials; ++trial) {
      const ImageCase c = MakeImageCase(&rng, lens);
      int clock_block = 0;
      Blocks b = ImageBlocks(c.scene, &clock_block);
      std::vector<Eigen::Vector2d> noisy = c.uv;
      // Inliers well inside Huber's kink (|r| <= 1.5 sigma vs 3), so that the
      // numeric differences do not straddle it.
      for (auto& p : noisy) p += Eigen::Vector2d(Uniform(&rng, -0.5, 0.5), Uniform(&rng, -0.5, 0.5));
      noisy[3].x() += 15.0;  // an outlier: Huber active on that corner
      auto cf = MakeImageCost(c, noisy, 0.5, RobustLoss{LossType::kHuber, 3.0});
      ExpectGradientCheckerPasses(*cf, &b);
      ExpectTangentCentralDifferences(*cf, &b, 1e-6, clock_block, 1e-5);
      const RowMatrix J = ExpectClockDerivativeMatchesCentralDifferences(*cf, &b, clock_block);
      // Known relations of the clock model: dt_robot/d offset = 1,
      // dt_robot/d drift = t_true, dt_robot/d latency = -(1 + drift).
      const double t_true = c.t_pc - c.scene.clock[2];
      EXPECT_GT(J.col(0).norm(), 1.0);  // the image moves with time
      EXPECT_LT((J.col(1) - t_true * J.col(0)).norm(), 1e-9 * J.col(1).norm());
      EXPECT_LT((J.col(2) + (1.0 + c.scene.clock[1]) * J.col(0)).norm(), 1e-9 * J.col(2).norm());
    }
  }
}

// Eye-to-hand (invert_robot): the slots hold T_base_cam and T_tool_target and the chain is
// T_cam_target = T_base_cam^-1 T_base_tool(t) T_tool_target. The eye-to-hand slots are built by Pose algebra so that
// this chain gives the eye-in-hand scene's view at the image's instant: the residual is zero for that scene's
// independently predicted corners, and far from zero without the flag.
TEST(ImageResidual, EyeToHandChainSeesTheTargetOnTheToolAndPassesTheGradientChecker) {
  std::mt19937 rng(74);
  for (LensModel lens : {LensModel::kPinholeRadTan, LensModel::kEquidistant}) {
    for (int trial = 0; trial < kTrials; ++trial) {
      const ImageCase c = MakeImageCase(&rng, lens);
      const Scene& s = c.scene;
      const Pose S = s.spline.PoseAt(s.RobotTimeOf(c.t_pc, true));
      const Pose T_cam_target = (S * s.T_tool_cam).Inverse() * s.T_base_target;
      const Pose T_tool_target(ExpQ(RandomVector(&rng, 0.5)), RandomVector(&rng, 0.1));
      const Pose T_base_cam = S * T_tool_target * T_cam_target.Inverse();
      Blocks b;
      AddKnots(s, &b);
      b.AddQ(T_base_cam.q);
      b.AddV(T_base_cam.p);
      b.AddQ(T_tool_target.q);
      b.AddV(T_tool_target.p);
      b.Add(s.intr, kNumIntrinsics);
      const int clock_block = b.Add(s.clock, 3);
      auto make = [&](const std::vector<Eigen::Vector2d>& uv, RobustLoss loss, bool invert) {
        return std::unique_ptr<ceres::CostFunction>(ImageResidual::Create(new ImageResidual(
            s.lens, s.points, uv, c.t_pc, s.SegmentStart(), 1.0 / s.spline.dt, 0.5, loss, invert)));
      };
      EXPECT_LT(Evaluate(*make(c.uv, RobustLoss{}, true), &b).cwiseAbs().maxCoeff(), 1e-8 / 0.5) << LensModelName(lens);
      // The eye-in-hand chain on the same blocks predicts other corners (or none: behind the camera).
      Blocks b2 = b;
      auto plain = make(c.uv, RobustLoss{}, false);
      std::vector<double*> ptrs = b2.Pointers();
      std::vector<double> r(plain->num_residuals());
      if (plain->Evaluate(ptrs.data(), r.data(), nullptr))
        EXPECT_GT(Eigen::Map<Eigen::VectorXd>(r.data(), r.size()).cwiseAbs().maxCoeff(), 2.0);
      std::vector<Eigen::Vector2d> noisy = c.uv;
      for (auto& p : noisy) p += Eigen::Vector2d(Uniform(&rng, -0.5, 0.5), Uniform(&rng, -0.5, 0.5));
      auto cf = make(noisy, RobustLoss{LossType::kHuber, 3.0}, true);
      ExpectGradientCheckerPasses(*cf, &b);
      ExpectTangentCentralDifferences(*cf, &b, 1e-6, clock_block, 1e-5);
    }
  }
}

TEST(ImageResidual, RobustLossDownWeightsOnlyTheOutlierCorner) {
  std::mt19937 rng(73);
  for (int trial = 0; trial < kTrials; ++trial) {
    const ImageCase c = MakeImageCase(&rng, LensModel::kPinholeRadTan);
    int clock_block = 0;
    Blocks b = ImageBlocks(c.scene, &clock_block);
    const double sigma = 1.0, scale = 3.0;
    std::vector<Eigen::Vector2d> meas = c.uv;
    for (auto& p : meas) p += Eigen::Vector2d(Uniform(&rng, -0.5, 0.5), Uniform(&rng, -0.5, 0.5));
    const int j = 7;
    meas[j] = c.uv[j] + Eigen::Vector2d(6.0, -8.0);  // 10 sigma
    const Eigen::VectorXd plain = Evaluate(*MakeImageCost(c, meas, sigma, RobustLoss{}), &b);
    const Eigen::VectorXd huber = Evaluate(*MakeImageCost(c, meas, sigma, RobustLoss{LossType::kHuber, scale}), &b);
    const Eigen::VectorXd cauchy =
        Evaluate(*MakeImageCost(c, meas, sigma, RobustLoss{LossType::kCauchy, scale}), &b);
    for (int k = 0; k < static_cast<int>(c.uv.size()); ++k) {
      const Eigen::Vector2d rp = plain.segment<2>(2 * k), rh = huber.segment<2>(2 * k), rc = cauchy.segment<2>(2 * k);
      const double s = rp.squaredNorm();
      if (k == j) {
        EXPECT_NEAR(s, 100.0, 1e-6);
        EXPECT_NEAR(rh.squaredNorm(), 2 * scale * std::sqrt(s) - scale * scale, 1e-9);
        EXPECT_NEAR(rc.squaredNorm(), scale * scale * std::log1p(s / (scale * scale)), 1e-9);
        EXPECT_NEAR(rh.normalized().dot(rp.normalized()), 1.0, 1e-12);
      } else {
        ASSERT_LT(s, scale * scale);
        EXPECT_EQ(rh, rp) << k;  // inliers unchanged by Huber
        EXPECT_NEAR(rc.squaredNorm(), scale * scale * std::log1p(s / (scale * scale)), 1e-12);
      }
    }
  }
}

TEST(ImageResidual, PointBehindCameraFailsTheEvaluation) {
  std::mt19937 rng(74);
  const ImageCase c = MakeImageCase(&rng, LensModel::kPinholeRadTan);
  int clock_block = 0;
  Blocks b = ImageBlocks(c.scene, &clock_block);
  // The camera sits about 0.6 m below the target looking up (base +z): move
  // the target 2 m down so that it is behind the camera.
  b.values[11][2] -= 2.0;
  auto cf = MakeImageCost(c, c.uv, 1.0, RobustLoss{});
  Eigen::VectorXd r(cf->num_residuals());
  std::vector<double*> params = b.Pointers();
  EXPECT_FALSE(cf->Evaluate(params.data(), r.data(), nullptr));
}

// ---------------------------------------------------------------- IMU

struct ImuCase {
  Scene scene;
  double t_pc;
  Eigen::Vector3d gyro, accel;  // model readings
};

// IMU readings predicted independently of the residual: the IMU's pose
// T_base_imu(t) = T_base_tool(t) * T_tool_cam * T_cam_imu from PoseSpline::PoseAt,
// differentiated by central differences in time:
//   w_imu = Log(R(t-h)^T R(t+h)) / 2h,   a_base_imu = (p(t+h) - 2 p(t) + p(t-h)) / h^2
//   gyro  = M_g w_imu + b_g,             accel = M_a R_base_imu^T (a_base_imu - g_base) + b_a
void PredictImuIndependently(const Scene& s, double t_pc, Eigen::Vector3d* gyro, Eigen::Vector3d* accel) {
  const double t = s.RobotTimeOf(t_pc, false);
  const Pose T_tool_imu = s.T_tool_cam * s.T_cam_imu;
  auto imu_pose = [&](double tt) { return s.spline.PoseAt(tt) * T_tool_imu; };
  const double h = 1e-4, hw = 1e-5;  // s
  const Pose minus = imu_pose(t - h), mid = imu_pose(t), plus = imu_pose(t + h);
  const Eigen::Vector3d w_imu =
      LogQ(Eigen::Quaterniond(imu_pose(t - hw).q.conjugate() * imu_pose(t + hw).q)) / (2 * hw);
  const Eigen::Vector3d a_base = (plus.p - 2.0 * mid.p + minus.p) / (h * h);
  const Eigen::Vector3d tilt(s.tilt[0], s.tilt[1], 0.0);
  const Eigen::Vector3d g_base = Eigen::AngleAxisd(tilt.norm(), tilt.normalized()) * Eigen::Vector3d(0, 0, -kGravity);
  *gyro = s.M_g * w_imu + s.b_g;
  *accel = s.M_a * (mid.R().transpose() * (a_base - g_base)) + s.b_a;
}

ImuCase MakeImuCase(std::mt19937* rng) {
  ImuCase c{MakeScene(rng, LensModel::kPinholeRadTan), 0.0, {}, {}};
  const double t_robot = c.scene.SegmentStart() + Uniform(rng, 0.1, 0.9) * c.scene.spline.dt;
  c.t_pc = c.scene.PcStamp(t_robot, false);
  PredictImuIndependently(c.scene, c.t_pc, &c.gyro, &c.accel);
  return c;
}

constexpr double kSigmaGyro = 0.002;  // rad/s
constexpr double kSigmaAccel = 0.02;  // m/s^2

std::unique_ptr<ceres::CostFunction> MakeImuCost(const ImuCase& c, const Eigen::Vector3d& gyro,
                                                 const Eigen::Vector3d& accel, RobustLoss gyro_loss,
                                                 RobustLoss accel_loss) {
  return std::unique_ptr<ceres::CostFunction>(
      ImuResidual::Create(new ImuResidual(gyro, accel, c.t_pc, c.scene.SegmentStart(), 1.0 / c.scene.spline.dt,
                                          kSigmaGyro, kSigmaAccel, kGravity, gyro_loss, accel_loss)));
}

Blocks ImuBlocks(const Scene& s, int* clock_block) {
  Blocks b;
  AddKnots(s, &b);
  b.AddQ(s.T_tool_cam.q);
  b.AddV(s.T_tool_cam.p);
  b.AddQ(s.T_cam_imu.q);
  b.AddV(s.T_cam_imu.p);
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Mg = s.M_g;
  b.Add(Mg.data(), 9);
  b.AddV(s.b_g);
  const double ma[6] = {s.M_a(0, 0), s.M_a(1, 0), s.M_a(1, 1), s.M_a(2, 0), s.M_a(2, 1), s.M_a(2, 2)};
  b.Add(ma, 6);
  b.AddV(s.b_a);
  b.Add(s.tilt, 2);
  *clock_block = b.Add(s.clock, 3);
  return b;
}

TEST(ImuResidual, ZeroForReadingsFromFiniteDifferencesOfTheImuPose) {
  std::mt19937 rng(81);
  for (int trial = 0; trial < kTrials; ++trial) {
    const ImuCase c = MakeImuCase(&rng);
    int clock_block = 0;
    Blocks b = ImuBlocks(c.scene, &clock_block);
    const Eigen::VectorXd r = Evaluate(*MakeImuCost(c, c.gyro, c.accel, RobustLoss{}, RobustLoss{}), &b);
    // In physical units: the finite differences are good to ~1e-7.
    EXPECT_LT((r.head<3>() * kSigmaGyro).norm(), 1e-7) << r.transpose();
    EXPECT_LT((r.tail<3>() * kSigmaAccel).norm(), 1e-5) << r.transpose();
    // The readings are not trivial: the rig rotates and accelerates.
    EXPECT_GT((c.gyro - c.scene.b_g).norm(), 0.05);
    // Hand-checked shift: 0.01 rad/s on gyro x, 0.2 m/s^2 on accel y.
    const Eigen::VectorXd r1 = Evaluate(
        *MakeImuCost(c, c.gyro + Eigen::Vector3d(0.01, 0, 0), c.accel + Eigen::Vector3d(0, 0.2, 0), RobustLoss{},
                     RobustLoss{}),
        &b);
    Eigen::VectorXd expected = r;
    expected[0] -= 0.01 / kSigmaGyro;
    expected[4] -= 0.2 / kSigmaAccel;
    EXPECT_LT((r1 - expected).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(ImuResidual, TangentialAccelerationTermHasPlusSign) {
  // With the lever arm, the accelerometer sees a_tool + R (alpha x r + w x (w x r));
  // the finite-difference readings above would not match the other sign.
  std::mt19937 rng(82);
  const ImuCase c = MakeImuCase(&rng);
  int clock_block = 0;
  Blocks b = ImuBlocks(c.scene, &clock_block);
  const double t = c.scene.RobotTimeOf(c.t_pc, false);
  const auto e = c.scene.spline.Evaluate(t);
  const Eigen::Vector3d r_tool = c.scene.T_tool_cam * c.scene.T_cam_imu.p;
  const Eigen::Matrix3d R_base_imu = (e.q * c.scene.T_tool_cam.q * c.scene.T_cam_imu.q).toRotationMatrix();
  const Eigen::Vector3d tangential = c.scene.M_a * (R_base_imu.transpose() * (e.q * e.alpha.cross(r_tool)));
  ASSERT_GT(tangential.norm(), 10 * kSigmaAccel);  // large enough to tell the signs apart
  const Eigen::VectorXd r_plus = Evaluate(*MakeImuCost(c, c.gyro, c.accel, RobustLoss{}, RobustLoss{}), &b);
  const Eigen::VectorXd r_minus =
      Evaluate(*MakeImuCost(c, c.gyro, c.accel - 2 * tangential, RobustLoss{}, RobustLoss{}), &b);
  EXPECT_LT(r_plus.tail<3>().norm(), 1e-2);
  EXPECT_GT(r_minus.tail<3>().norm(), 15.0);
}

TEST(ImuResidual, JacobiansPassGradientCheckerIncludingClock) {
  std::mt19937 rng(83);
  for (int trial = 0; trial < kTrials; ++trial) {
    const ImuCase c = MakeImuCase(&rng);
    int clock_block = 0;
    Blocks b = ImuBlocks(c.scene, &clock_block);
    // Noisy readings; on odd trials an outlier gyro triad (Huber active).
    Eigen::Vector3d gyro = c.gyro + RandomVector(&rng, kSigmaGyro), accel = c.accel + RandomVector(&rng, kSigmaAccel);
    if (trial % 2) gyro.x() += 30 * kSigmaGyro;
    auto cf = MakeImuCost(c, gyro, accel, RobustLoss{LossType::kHuber, 3.0}, RobustLoss{LossType::kCauchy, 3.0});
    ExpectGradientCheckerPasses(*cf, &b);
    ExpectTangentCentralDifferences(*cf, &b, 1e-6, clock_block, 1e-7);
    const RowMatrix J = ExpectClockDerivativeMatchesCentralDifferences(*cf, &b, clock_block);
    EXPECT_GT(J.col(0).norm(), 1.0);
    EXPECT_LT((J.col(1) - c.t_pc * J.col(0)).norm(), 1e-9 * J.col(1).norm());
    EXPECT_EQ(J.col(2).norm(), 0.0);  // IMU stamps carry no camera latency
  }
}

TEST(ImuResidual, RobustLossActsPerTriad) {
  std::mt19937 rng(84);
  for (int trial = 0; trial < kTrials; ++trial) {
    const ImuCase c = MakeImuCase(&rng);
    int clock_block = 0;
    Blocks b = ImuBlocks(c.scene, &clock_block);
    const RobustLoss huber{LossType::kHuber, 3.0};
    const bool gyro_out = trial % 2 == 0;
    Eigen::Vector3d gyro = c.gyro, accel = c.accel;
    if (gyro_out) {
      gyro += Eigen::Vector3d(0, 20 * kSigmaGyro, 0);
    } else {
      accel += Eigen::Vector3d(0, 0, 20 * kSigmaAccel);
    }
    const Eigen::VectorXd plain = Evaluate(*MakeImuCost(c, gyro, accel, RobustLoss{}, RobustLoss{}), &b);
    const Eigen::VectorXd robust = Evaluate(*MakeImuCost(c, gyro, accel, huber, huber), &b);
    const Eigen::Vector3d out_plain = gyro_out ? plain.head<3>() : plain.tail<3>();
    const Eigen::Vector3d out_robust = gyro_out ? robust.head<3>() : robust.tail<3>();
    const Eigen::Vector3d in_plain = gyro_out ? plain.tail<3>() : plain.head<3>();
    const Eigen::Vector3d in_robust = gyro_out ? robust.tail<3>() : robust.head<3>();
    const double s = out_plain.squaredNorm();
    EXPECT_NEAR(s, 400.0, 1.0);
    EXPECT_NEAR(out_robust.squaredNorm(), 2 * 3.0 * std::sqrt(s) - 9.0, 1e-9);
    EXPECT_EQ(in_robust, in_plain);  // the other triad is unchanged
  }
}

// ---------------------------------------------------------------- priors

// ---- the IMU biases as random walks (residuals/bias_walk.h) ----

TEST(BiasWalkPrior, KnownValueAndGradientChecker) {
  // density 1e-3 over dt = 4 s: sigma of the step 2e-3.
  const BiasWalkPrior prior(1e-3, 4.0);
  Blocks b;
  b.AddV(Eigen::Vector3d(1e-3, 2e-3, 3e-3));
  b.AddV(Eigen::Vector3d(1.1e-3, 1.8e-3, 3e-3));
  std::vector<RowMatrix> J;
  const Eigen::VectorXd r = Evaluate(prior, &b, &J);
  EXPECT_NEAR(r[0], 0.05, 1e-12);
  EXPECT_NEAR(r[1], -0.1, 1e-12);
  EXPECT_NEAR(r[2], 0.0, 1e-15);
  EXPECT_NEAR(J[0](0, 0), -500.0, 1e-9);
  EXPECT_NEAR(J[1](2, 2), 500.0, 1e-9);
  EXPECT_EQ(J[1](0, 1), 0.0);
  ExpectGradientCheckerPasses(prior, &b);
}

// The walk's IMU residual: knots chosen so that the interpolation at the sample gives the scene's biases, with the
// readings predicted independently (finite differences of the IMU pose): the residual vanishes, as the constant-bias
// residual does; with the knots swapped it does not.
TEST(WalkImuCost, VanishesWhenTheInterpolatedBiasIsTheTrueOneAndPassesGradientChecker) {
  std::mt19937 rng(91);
  for (int trial = 0; trial < kTrials; ++trial) {
    const ImuCase c = MakeImuCase(&rng);
    int clock_block = 0;
    Blocks b = ImuBlocks(c.scene, &clock_block);
    const double lg = Uniform(&rng, 0.1, 0.9), la = Uniform(&rng, 0.1, 0.9);
    const Eigen::Vector3d g_next = c.scene.b_g + RandomVector(&rng, 0.02);
    const Eigen::Vector3d a_next = c.scene.b_a + RandomVector(&rng, 0.2);
    // (1 - l) b_k + l b_next = b  =>  b_k = (b - l b_next) / (1 - l)
    const Eigen::Vector3d g_k = (c.scene.b_g - lg * g_next) / (1 - lg), a_k = (c.scene.b_a - la * a_next) / (1 - la);
    Blocks w = b;
    w.values[WalkImuCost::kGyroBias].assign(g_k.data(), g_k.data() + 3);
    w.values[WalkImuCost::kAccelBias].assign(a_k.data(), a_k.data() + 3);
    w.AddV(g_next);
    w.AddV(a_next);
    const WalkImuCost walk(MakeImuCost(c, c.gyro, c.accel, RobustLoss{}, RobustLoss{}).release(), lg, la);
    ASSERT_EQ(walk.parameter_block_sizes().size(), 20u);
    const Eigen::VectorXd r = Evaluate(walk, &w);
    EXPECT_LT((r.head<3>() * kSigmaGyro).norm(), 1e-7) << r.transpose();
    EXPECT_LT((r.tail<3>() * kSigmaAccel).norm(), 1e-5) << r.transpose();
    // The knots swapped: the interpolation is off by (1 - 2 l) (b_next - b_k) and the residual says so.
    Blocks swapped = w;
    std::swap(swapped.values[WalkImuCost::kGyroBias], swapped.values[18]);
    const Eigen::Vector3d expected_g = (1 - 2 * lg) * (g_next - g_k) * -1.0 / kSigmaGyro;
    const Eigen::VectorXd rs = Evaluate(walk, &swapped);
    EXPECT_LT((rs.head<3>() - r.head<3>() + expected_g).norm(), 1e-6 * expected_g.norm());
    // Only the gyro walks: 19 blocks, the accelerometer's bias is block 15 as in the constant model.
    const WalkImuCost gyro_only(MakeImuCost(c, c.gyro, c.accel, RobustLoss{}, RobustLoss{}).release(), lg, -1);
    ASSERT_EQ(gyro_only.parameter_block_sizes().size(), 19u);
    EXPECT_EQ(gyro_only.accel_next(), -1);
    Blocks wg = b;
    wg.values[WalkImuCost::kGyroBias].assign(g_k.data(), g_k.data() + 3);
    wg.AddV(g_next);
    EXPECT_LT((Evaluate(gyro_only, &wg) - Evaluate(*MakeImuCost(c, c.gyro, c.accel, RobustLoss{}, RobustLoss{}), &b))
                  .norm(),
              1e-9);
    // Noisy readings with a Huber loss: the Jacobians of every block, the two knots of each bias included.
    const Eigen::Vector3d gyro = c.gyro + RandomVector(&rng, kSigmaGyro), accel = c.accel + RandomVector(&rng, kSigmaAccel);
    const WalkImuCost noisy(
        MakeImuCost(c, gyro, accel, RobustLoss{LossType::kHuber, 3.0}, RobustLoss{LossType::kHuber, 3.0}).release(), lg,
        la);
    ExpectGradientCheckerPasses(noisy, &w);
  }
}

TEST(VectorPrior, KnownValueAndGradientChecker) {
  std::mt19937 rng(91);
  for (int n : {1, 3, 6, 9}) {
    Eigen::VectorXd mean(n), sigma(n), z(n);
    for (int i = 0; i < n; ++i) {
      mean[i] = Uniform(&rng, -5, 5);
      sigma[i] = Uniform(&rng, 0.01, 2.0);
      z[i] = Uniform(&rng, -3, 3);
    }
    VectorPrior prior(mean, sigma);
    ASSERT_EQ(prior.num_residuals(), n);
    Blocks b;
    b.AddV(mean);
    EXPECT_LT(Evaluate(prior, &b).norm(), 1e-15);
    Blocks b2;
    b2.AddV(mean + sigma.cwiseProduct(z));  // z sigmas away
    std::vector<RowMatrix> jac;
    EXPECT_LT((Evaluate(prior, &b2, &jac) - z).norm(), 1e-12);
    EXPECT_LT((jac[0] - RowMatrix(sigma.cwiseInverse().asDiagonal())).norm(), 1e-15);
    ExpectGradientCheckerPasses(prior, &b2);
  }
}

TEST(RotationPrior, KnownValueAndGradientChecker) {
  std::mt19937 rng(92);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Quaterniond mean = ExpQ(RandomVector(&rng, 2.0));
    const Eigen::Vector3d sigma(Uniform(&rng, 0.001, 0.1), Uniform(&rng, 0.001, 0.1), Uniform(&rng, 0.001, 0.1));
    std::unique_ptr<ceres::CostFunction> cf(RotationPrior::Create(mean, sigma));
    Blocks b;
    b.AddQ(mean);
    EXPECT_LT(Evaluate(*cf, &b).norm(), 1e-12);
    // q = Exp(delta) * mean (left, full angle)  =>  r = delta / sigma.
    const Eigen::Vector3d delta = RandomVector(&rng, 0.3);
    Blocks b2;
    b2.AddQ(ExpQ(delta) * mean);
    EXPECT_LT((Evaluate(*cf, &b2) - delta.cwiseQuotient(sigma)).norm(), 1e-9);
    ExpectGradientCheckerPasses(*cf, &b2);
    // In the tangent space of the manifold the Jacobian at the mean is diag(1/sigma).
    std::vector<RowMatrix> jac;
    Evaluate(*cf, &b, &jac);
    Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jac;
    kQuaternionManifold.PlusJacobian(b.values[0].data(), plus_jac.data());
    EXPECT_LT((jac[0] * plus_jac - RowMatrix(sigma.cwiseInverse().asDiagonal())).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace rigcal
