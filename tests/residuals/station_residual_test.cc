// Tests of the static problems' corner residuals (include/rigcal/residuals/station_residual.h):
//  (a) known values: the prediction written independently here (Pose algebra and OpenCV's projectPoints for the
//      pinhole model) plus a known pixel offset gives offset / sigma; the robot rows of MeasuredStationResidual
//      give a known rotation and translation error over their sigmas;
//  (b) the Jacobian of every parameter block in its tangent space (LeftQuaternionManifold on quaternions)
//      against central differences of Evaluate, and ceres::GradientChecker's probe.
#include "rigcal/residuals/station_residual.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/models/camera.h"
#include "rigcal/residuals/manifolds.h"

namespace rigcal {
namespace {

constexpr double kSigmaPx = 0.5;
const double kIntrinsics[9] = {610.0, 605.0, 318.0, 242.0, -0.12, 0.05, 0.001, -0.0007, 0.01};

std::vector<Eigen::Vector3d> BoardPoints() {
  std::vector<Eigen::Vector3d> pts;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 5; ++c) pts.emplace_back(0.03 * c, 0.03 * r, 0.0);
  return pts;
}

// OpenCV's projection of the board through T_cam_target with kIntrinsics (independent of models/camera.h).
std::vector<Eigen::Vector2d> OpenCvPixels(const std::vector<Eigen::Vector3d>& pts, const Pose& T_ct) {
  std::vector<cv::Point3d> obj;
  for (const auto& p : pts) obj.emplace_back(p.x(), p.y(), p.z());
  const Eigen::Vector3d rv = T_ct.RotVec();
  const cv::Mat rvec = (cv::Mat_<double>(3, 1) << rv.x(), rv.y(), rv.z());
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << T_ct.p.x(), T_ct.p.y(), T_ct.p.z());
  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << kIntrinsics[0], 0, kIntrinsics[2], 0, kIntrinsics[1], kIntrinsics[3], 0, 0, 1);
  const cv::Mat dist =
      (cv::Mat_<double>(5, 1) << kIntrinsics[4], kIntrinsics[5], kIntrinsics[6], kIntrinsics[7], kIntrinsics[8]);
  std::vector<cv::Point2d> px;
  cv::projectPoints(obj, rvec, tvec, K, dist, px);
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : px) out.emplace_back(p.x, p.y);
  return out;
}

// A known offset per corner (px): corner j is measured (0.3 j, -0.2 j) / 10 px away from the prediction.
Eigen::Vector2d Offset(size_t j) { return Eigen::Vector2d(0.03 * j, -0.02 * j); }

// Parameter blocks of one cost function and their manifolds.
struct Params {
  std::vector<std::vector<double>> values;
  std::vector<bool> quaternion;
  void AddPose(const Pose& T) {
    values.push_back({T.q.x(), T.q.y(), T.q.z(), T.q.w()});
    quaternion.push_back(true);
    values.push_back({T.p.x(), T.p.y(), T.p.z()});
    quaternion.push_back(false);
  }
  void AddIntrinsics() { AddVector(std::vector<double>(kIntrinsics, kIntrinsics + 9)); }
  void AddVector(std::vector<double> v) {  // a Euclidean block (the board warp's 2 entries, m)
    values.push_back(std::move(v));
    quaternion.push_back(false);
  }
  std::vector<double*> Pointers() {
    std::vector<double*> out;
    for (auto& v : values) out.push_back(v.data());
    return out;
  }
};

Eigen::VectorXd Residual(const ceres::CostFunction& cf, Params* p) {
  Eigen::VectorXd r(cf.num_residuals());
  const std::vector<double*> ptr = p->Pointers();
  EXPECT_TRUE(cf.Evaluate(ptr.data(), r.data(), nullptr));
  return r;
}

// The corner rows of `r` are the known offsets over sigma (Offset(j) / kSigmaPx) for the first n corners.
void ExpectKnownOffsets(const Eigen::VectorXd& r, size_t n, double tol) {
  for (size_t j = 0; j < n; ++j) {
    EXPECT_NEAR(r[2 * j], Offset(j).x() / kSigmaPx, tol) << j;
    EXPECT_NEAR(r[2 * j + 1], Offset(j).y() / kSigmaPx, tol) << j;
  }
}

// Tangent-space Jacobians (analytic by autodiff, through PlusJacobian on quaternions) against central
// differences of Evaluate with Plus(x, +-h e_k): |J - J_num| <= tol (1 + |J_num|) per entry.
void ExpectTangentJacobiansMatch(const ceres::CostFunction& cf, Params* p, double tol) {
  const LeftQuaternionManifold qm;
  const int m = cf.num_residuals();
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jac(p->values.size());
  std::vector<double*> jp;
  for (size_t k = 0; k < p->values.size(); ++k) {
    jac[k].resize(m, p->values[k].size());
    jp.push_back(jac[k].data());
  }
  Eigen::VectorXd r(m);
  std::vector<double*> ptr = p->Pointers();
  ASSERT_TRUE(cf.Evaluate(ptr.data(), r.data(), jp.data()));
  for (size_t k = 0; k < p->values.size(); ++k) {
    Eigen::MatrixXd J = jac[k];
    const int n = p->quaternion[k] ? 3 : static_cast<int>(p->values[k].size());
    if (p->quaternion[k]) {
      Eigen::Matrix<double, 4, 3, Eigen::RowMajor> P;
      qm.PlusJacobian(p->values[k].data(), P.data());
      J = J * P;
    }
    const std::vector<double> x0 = p->values[k];
    for (int i = 0; i < n; ++i) {
      const double h = p->quaternion[k] ? 1e-6 : 1e-6 * std::max(1.0, std::abs(x0[i]));
      Eigen::VectorXd rp, rm;
      for (int sgn : {1, -1}) {
        if (p->quaternion[k]) {
          Eigen::Vector3d d = Eigen::Vector3d::Zero();
          d[i] = sgn * h;
          qm.Plus(x0.data(), d.data(), p->values[k].data());
        } else {
          p->values[k][i] = x0[i] + sgn * h;
        }
        (sgn > 0 ? rp : rm) = Residual(cf, p);
        p->values[k] = x0;
      }
      const Eigen::VectorXd num = (rp - rm) / (2 * h);
      const double worst = ((J.col(i) - num).array().abs() / (1.0 + num.array().abs())).maxCoeff();
      Eigen::Index row;
      ((J.col(i) - num).array().abs() / (1.0 + num.array().abs())).maxCoeff(&row);
      EXPECT_LT(worst, tol) << "block " << k << " coordinate " << i << " row " << row << ": " << J(row, i) << " vs "
                            << num[row] << " r " << r[row];
    }
  }
  // GradientChecker's probe with the same manifolds must evaluate and report its numeric Jacobians.
  std::vector<const ceres::Manifold*> manifolds;
  for (bool q : p->quaternion) manifolds.push_back(q ? &qm : nullptr);
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-6;
  ceres::GradientChecker checker(&cf, &manifolds, nd);
  ceres::GradientChecker::ProbeResults res;
  checker.Probe(ptr.data(), 1e-5, &res);
  ASSERT_TRUE(res.return_value) << res.error_log;
  for (size_t k = 0; k < res.local_jacobians.size(); ++k) {
    const ceres::Matrix& A = res.local_jacobians[k];
    const ceres::Matrix& N = res.local_numeric_jacobians[k];
    EXPECT_LT(((A - N).array().abs() / (1.0 + N.array().abs())).maxCoeff(), tol) << "GradientChecker block " << k;
  }
}

const Pose kBaseTool = Pose::FromRotVec(Eigen::Vector3d(2.9, 0.2, -0.1), Eigen::Vector3d(0.45, -0.1, 0.62));
const Pose kToolCam = Pose::FromRotVec(Eigen::Vector3d(0.05, -0.03, 0.4), Eigen::Vector3d(0.02, -0.05, 0.08));
// The target about 0.5 m in front of the camera.
Pose BaseTarget() {
  const Pose T_cam_target = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  return kBaseTool * kToolCam * T_cam_target;
}

TEST(BoardPoseResidual, KnownOffsetGivesOffsetOverSigma) {
  const auto pts = BoardPoints();
  const Pose T_ct = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, T_ct);
  for (size_t j = 0; j < uv.size(); ++j) uv[j] -= Offset(j);
  std::unique_ptr<ceres::CostFunction> cf(
      BoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{}));
  ASSERT_EQ(cf->num_residuals(), 2 * static_cast<int>(pts.size()));
  Params p;
  p.AddPose(T_ct);
  p.AddIntrinsics();
  const Eigen::VectorXd r = Residual(*cf, &p);
  ExpectKnownOffsets(r, pts.size(), 1e-9);
}

TEST(BoardPoseResidual, HuberScalesOnlyTheCornerBeyondItsScale) {
  const auto pts = BoardPoints();
  const Pose T_ct = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, T_ct);
  uv[7] -= Eigen::Vector2d(4.0 * kSigmaPx, 0.0);  // 4 sigma, beyond Huber's 3
  std::unique_ptr<ceres::CostFunction> cf(
      BoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{LossType::kHuber, 3.0}));
  Params p;
  p.AddPose(T_ct);
  p.AddIntrinsics();
  const Eigen::VectorXd r = Residual(*cf, &p);
  // Huber: |r'|^2 = 2 c |r| - c^2 = 2 * 3 * 4 - 9 = 15.
  EXPECT_NEAR(r.segment<2>(14).squaredNorm(), 15.0, 1e-9);
  for (size_t j = 0; j < pts.size(); ++j)
    if (j != 7) EXPECT_LT(r.segment<2>(2 * j).norm(), 1e-9) << j;
}

// Camera k of a rig sees the board through T_cam0_camk: T_camk_target = T_cam0_camk^-1 T_cam0_target, written here
// with the Pose algebra and projected by OpenCV.
const Pose kCam0Cam1 = Pose::FromRotVec(Eigen::Vector3d(0.01, -0.02, 0.005), Eigen::Vector3d(0.11, 0.002, -0.001));

TEST(RigBoardPoseResidual, KnownOffsetThroughTheSecondCamerasPose) {
  const auto pts = BoardPoints();
  const Pose T_0t = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(0.02, -0.04, 0.5));
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, kCam0Cam1.Inverse() * T_0t);
  for (size_t j = 0; j < uv.size(); ++j) uv[j] -= Offset(j);
  std::unique_ptr<ceres::CostFunction> cf(
      RigBoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{}));
  ASSERT_EQ(cf->num_residuals(), 2 * static_cast<int>(pts.size()));
  Params p;
  p.AddPose(T_0t);
  p.AddPose(kCam0Cam1);
  p.AddIntrinsics();
  const Eigen::VectorXd r = Residual(*cf, &p);
  ExpectKnownOffsets(r, pts.size(), 1e-8);
  // With T_cam0_camk the identity the residual is camera 0's (BoardPoseResidual) exactly.
  std::unique_ptr<ceres::CostFunction> cf0(
      BoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{}));
  Params p0, pi;
  p0.AddPose(T_0t);
  p0.AddIntrinsics();
  pi.AddPose(T_0t);
  pi.AddPose(Pose());
  pi.AddIntrinsics();
  EXPECT_LT((Residual(*cf0, &p0) - Residual(*cf, &pi)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(StationResidual, KnownOffsetThroughTheHandEyeChain) {
  const auto pts = BoardPoints();
  const Pose T_bg = BaseTarget();
  const Pose T_ct = (kBaseTool * kToolCam).Inverse() * T_bg;
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, T_ct);
  for (size_t j = 0; j < uv.size(); ++j) uv[j] -= Offset(j);
  std::unique_ptr<ceres::CostFunction> cf(
      StationResidual::Create(LensModel::kPinholeRadTan, pts, uv, kBaseTool, kSigmaPx, RobustLoss{}));
  Params p;
  p.AddPose(kToolCam);
  p.AddPose(T_bg);
  p.AddIntrinsics();
  const Eigen::VectorXd r = Residual(*cf, &p);
  ExpectKnownOffsets(r, pts.size(), 1e-8);
}

TEST(MeasuredStationResidual, RobotRowsAreTheMeasurementErrorOverSigma) {
  const auto pts = BoardPoints();
  const Pose T_bg = BaseTarget();
  const std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, (kBaseTool * kToolCam).Inverse() * T_bg);
  // The controller reports R_meas = R_i Exp(-phi), p_meas = p_i - dp: then Log(R_meas^T R_i) = phi.
  const Eigen::Vector3d phi(0.004, -0.002, 0.003), dp(0.001, 0.002, -0.0015);
  const Pose meas(kBaseTool.q * ExpQ(Eigen::Vector3d(-phi)), kBaseTool.p - dp);
  const double s_rot = 0.002, s_pos = 0.0005;
  std::unique_ptr<ceres::CostFunction> cf(
      MeasuredStationResidual::Create(LensModel::kPinholeRadTan, pts, uv, meas, kSigmaPx, s_rot, s_pos, RobustLoss{}));
  ASSERT_EQ(cf->num_residuals(), 2 * static_cast<int>(pts.size()) + 6);
  Params p;
  p.AddPose(kBaseTool);
  p.AddPose(kToolCam);
  p.AddPose(T_bg);
  p.AddIntrinsics();
  const Eigen::VectorXd r = Residual(*cf, &p);
  const int m = 2 * static_cast<int>(pts.size());
  EXPECT_LT(r.head(m).cwiseAbs().maxCoeff(), 1e-8);  // the corners fit exactly
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r[m + k], phi[k] / s_rot, 1e-9) << k;
    EXPECT_NEAR(r[m + 3 + k], dp[k] / s_pos, 1e-9) << k;
  }
}

TEST(StationResiduals, JacobiansMatchCentralDifferencesInTheTangentSpaces) {
  const auto pts = BoardPoints();
  const Pose T_bg = BaseTarget();
  // Corners 0 .. 9 measured within 1 sigma (whitened |r| <= 0.65), 10 .. 19 about 7 sigma off: with Huber at 1 sigma
  // the loss acts on the second half, away from its kink (near |r| = c the third derivative of the rescaled residual
  // is large and central differences lose their accuracy, not the Jacobian).
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, (kBaseTool * kToolCam).Inverse() * T_bg);
  for (size_t j = 0; j < uv.size(); ++j) uv[j] -= j < 10 ? Offset(j) : Eigen::Vector2d(3.0, -2.0);
  const Pose meas(kBaseTool.q * ExpQ(Eigen::Vector3d(0.003, 0.001, -0.002)), kBaseTool.p + Eigen::Vector3d(1e-3, 0, 0));
  for (LossType loss : {LossType::kNone, LossType::kHuber}) {
    SCOPED_TRACE(LossName(loss));
    const RobustLoss l{loss, 1.0};
    {
      std::unique_ptr<ceres::CostFunction> cf(
          BoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, l));
      Params p;
      p.AddPose((kBaseTool * kToolCam).Inverse() * T_bg);
      p.AddIntrinsics();
      ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
    }
    {
      std::unique_ptr<ceres::CostFunction> cf(
          RigBoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, l));
      Params p;
      p.AddPose(kCam0Cam1 * (kBaseTool * kToolCam).Inverse() * T_bg);
      p.AddPose(kCam0Cam1);
      p.AddIntrinsics();
      ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
    }
    {
      std::unique_ptr<ceres::CostFunction> cf(
          StationResidual::Create(LensModel::kPinholeRadTan, pts, uv, kBaseTool, kSigmaPx, l));
      Params p;
      p.AddPose(kToolCam);
      p.AddPose(T_bg);
      p.AddIntrinsics();
      ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
    }
    {
      std::unique_ptr<ceres::CostFunction> cf(
          MeasuredStationResidual::Create(LensModel::kPinholeRadTan, pts, uv, meas, kSigmaPx, 0.002, 0.0005, l));
      Params p;
      p.AddPose(kBaseTool);
      p.AddPose(kToolCam);
      p.AddPose(T_bg);
      p.AddIntrinsics();
      ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
    }
  }
}

// A board bent by a known warp, written independently: the board's 4 x 5 corners span x in [0, 0.12], y in
// [0, 0.09], so corner (c, r) has x_r = c / 2 - 1, y_r = 2 r / 3 - 1 and moves along the target's z by
// w_x (1 - x_r^2) + w_y (1 - y_r^2). OpenCV projects the bent points; the warped residual of the flat board's
// points with the warp as its block gives the known offsets over sigma, and the unwarped one does not.
TEST(WarpedBoardPoseResidual, KnownWarpBendsTheBoardAsMrcalsParaboloid) {
  const auto pts = BoardPoints();
  const double w[2] = {0.002, -0.0015};  // m
  std::vector<Eigen::Vector3d> bent;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 5; ++c) {
      const double xr = c / 2.0 - 1.0, yr = 2.0 * r / 3.0 - 1.0;
      bent.emplace_back(0.03 * c, 0.03 * r, w[0] * (1 - xr * xr) + w[1] * (1 - yr * yr));
    }
  EXPECT_NEAR(bent[2].z(), w[0] * 1.0 + w[1] * 0.0, 1e-15);  // the middle of the top edge: x_r = 0, y_r = -1
  const Pose T_ct = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(bent, T_ct);
  for (size_t j = 0; j < uv.size(); ++j) uv[j] -= Offset(j);
  BoardWarp extent;
  ASSERT_TRUE(BoardWarp::Of(pts, &extent));
  TargetCorners tc = MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{});
  tc.extent = extent;
  std::unique_ptr<ceres::CostFunction> cf(WarpedBoardPoseResidual::Create(tc));
  Params p;
  p.AddPose(T_ct);
  p.AddIntrinsics();
  p.AddVector({w[0], w[1]});
  const Eigen::VectorXd r = Residual(*cf, &p);
  ExpectKnownOffsets(r, pts.size(), 1e-8);
  // The same corners seen as a flat board are off by the warp's parallax (pixels, not hundredths).
  std::unique_ptr<ceres::CostFunction> flat(
      BoardPoseResidual::Create(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{}));
  Params pf;
  pf.AddPose(T_ct);
  pf.AddIntrinsics();
  EXPECT_GT((Residual(*flat, &pf) - r).cwiseAbs().maxCoeff(), 0.5);
  // Camera k of a rig: the bent board through T_cam0_camk.
  const std::vector<Eigen::Vector2d> uv1 = OpenCvPixels(bent, kCam0Cam1.Inverse() * T_ct);
  TargetCorners tc1 = MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv1, kSigmaPx, RobustLoss{});
  tc1.extent = extent;
  std::unique_ptr<ceres::CostFunction> cf1(WarpedRigBoardPoseResidual::Create(tc1));
  Params p1;
  p1.AddPose(T_ct);
  p1.AddPose(kCam0Cam1);
  p1.AddIntrinsics();
  p1.AddVector({w[0], w[1]});
  EXPECT_LT(Residual(*cf1, &p1).cwiseAbs().maxCoeff(), 1e-8);
}

// The warp the Jacobian tests take theirs at (m), and the pixels of the board bent by it through T_ct: corners 0 .. 9
// Offset(j) from the prediction, 10 .. 19 about 7 sigma off (as JacobiansMatchCentralDifferencesInTheTangentSpaces).
const double kWarp[2] = {0.0012, -0.0007};
std::vector<Eigen::Vector2d> BentPixelsForJacobians(const std::vector<Eigen::Vector3d>& pts, const BoardWarp& extent,
                                                    const Pose& T_ct) {
  std::vector<Eigen::Vector3d> bent;
  for (const auto& X : pts) bent.push_back(extent.Bend(X, kWarp));
  std::vector<Eigen::Vector2d> uv = OpenCvPixels(bent, T_ct);
  for (size_t j = 0; j < uv.size(); ++j) uv[j] -= j < 10 ? Offset(j) : Eigen::Vector2d(3.0, -2.0);
  return uv;
}

TEST(WarpedBoardPoseResidual, JacobiansMatchCentralDifferencesWithTheWarpBlock) {
  const auto pts = BoardPoints();
  const Pose T_ct = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  // As JacobiansMatchCentralDifferencesInTheTangentSpaces: half of the corners within 1 sigma, half 7 sigma off,
  // away from Huber's kink (the pixels those of the board bent by the warp the Jacobians are taken at).
  BoardWarp extent;
  ASSERT_TRUE(BoardWarp::Of(pts, &extent));
  const double w[2] = {kWarp[0], kWarp[1]};
  const std::vector<Eigen::Vector2d> uv = BentPixelsForJacobians(pts, extent, T_ct);
  for (LossType loss : {LossType::kNone, LossType::kHuber}) {
    SCOPED_TRACE(LossName(loss));
    TargetCorners tc = MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{loss, 1.0});
    tc.extent = extent;
    {
      std::unique_ptr<ceres::CostFunction> cf(WarpedBoardPoseResidual::Create(tc));
      Params p;
      p.AddPose(T_ct);
      p.AddIntrinsics();
      p.AddVector({w[0], w[1]});
      ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
    }
    {
      std::unique_ptr<ceres::CostFunction> cf(WarpedRigBoardPoseResidual::Create(tc));
      Params p;
      p.AddPose(kCam0Cam1 * T_ct);
      p.AddPose(kCam0Cam1);
      p.AddIntrinsics();
      p.AddVector({w[0], w[1]});
      ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
    }
  }
}

// The hand-eye chain on a warped board: WarpedStationResidual is WarpedBoardPoseResidual of the composed pose, and
// WarpedMeasuredStationResidual adds the robot rows of MeasuredStationResidual; Jacobians of every block.
TEST(WarpedStationResidual, IsTheWarpedBoardResidualOfTheComposedPoseAndItsJacobiansMatch) {
  const auto pts = BoardPoints();
  const Pose T_bg = BaseTarget();
  const Pose T_ct = (kBaseTool * kToolCam).Inverse() * T_bg;
  BoardWarp extent;
  ASSERT_TRUE(BoardWarp::Of(pts, &extent));
  const double w[2] = {kWarp[0], kWarp[1]};
  const std::vector<Eigen::Vector2d> uv = BentPixelsForJacobians(pts, extent, T_ct);
  const Pose meas(kBaseTool.q * ExpQ(Eigen::Vector3d(0.003, 0.001, -0.002)), kBaseTool.p + Eigen::Vector3d(1e-3, 0, 0));
  for (LossType loss : {LossType::kNone, LossType::kHuber}) {
    SCOPED_TRACE(LossName(loss));
    TargetCorners tc = MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{loss, 1.0});
    tc.extent = extent;
    std::unique_ptr<ceres::CostFunction> board(WarpedBoardPoseResidual::Create(tc));
    std::unique_ptr<ceres::CostFunction> st(WarpedStationResidual::Create(tc, kBaseTool));
    std::unique_ptr<ceres::CostFunction> ms(WarpedMeasuredStationResidual::Create(tc, meas, 0.002, 0.0005));
    Params pb, ps, pm;
    pb.AddPose(T_ct);
    pb.AddIntrinsics();
    ps.AddPose(kToolCam);
    ps.AddPose(T_bg);
    ps.AddIntrinsics();
    pm.AddPose(kBaseTool);
    pm.AddPose(kToolCam);
    pm.AddPose(T_bg);
    pm.AddIntrinsics();
    for (Params* p : {&pb, &ps, &pm}) p->AddVector({w[0], w[1]});
    const Eigen::VectorXd rb = Residual(*board, &pb), rs = Residual(*st, &ps), rm = Residual(*ms, &pm);
    EXPECT_LT((rb - rs).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_LT((rb - rm.head(rb.size())).cwiseAbs().maxCoeff(), 1e-8);
    // The robot rows are MeasuredStationResidual's.
    std::unique_ptr<ceres::CostFunction> flat(
        MeasuredStationResidual::Create(LensModel::kPinholeRadTan, pts, uv, meas, kSigmaPx, 0.002, 0.0005,
                                        RobustLoss{loss, 1.0}));
    Params pf = pm;
    pf.values.pop_back();
    pf.quaternion.pop_back();
    EXPECT_LT((Residual(*flat, &pf).tail(6) - rm.tail(6)).cwiseAbs().maxCoeff(), 1e-12);
    ExpectTangentJacobiansMatch(*st, &ps, 2e-5);
    ExpectTangentJacobiansMatch(*ms, &pm, 2e-5);
  }
}

TEST(BoardWarp, ExtentNeedsBothAxes) {
  BoardWarp w;
  EXPECT_FALSE(BoardWarp::Of({}, &w));
  EXPECT_FALSE(BoardWarp::Of({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0, 0)}, &w));  // a line
  ASSERT_TRUE(BoardWarp::Of({Eigen::Vector3d(0.1, 0.2, 0), Eigen::Vector3d(0.5, 0.3, 0)}, &w));
  const double flat[2] = {0.001, 0.0};
  // The corners of the extent do not move; its middle moves by w_x + w_y.
  EXPECT_NEAR(w.Bend(Eigen::Vector3d(0.1, 0.2, 0), flat).z(), 0.0, 1e-15);
  EXPECT_NEAR(w.Bend(Eigen::Vector3d(0.3, 0.25, 0), flat).z(), 0.001, 1e-15);
}

TEST(StationResiduals, EquidistantModelJacobianMatches) {
  const auto pts = BoardPoints();
  const Pose T_ct = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  std::vector<Eigen::Vector2d> uv(pts.size(), Eigen::Vector2d(320, 240));
  std::unique_ptr<ceres::CostFunction> cf(
      BoardPoseResidual::Create(LensModel::kEquidistant, pts, uv, kSigmaPx, RobustLoss{}));
  Params p;
  p.AddPose(T_ct);
  p.values.push_back({380.0, 381.0, 320.0, 240.0, 0.02, -0.01, 0.003, -0.001, 0.0});
  p.quaternion.push_back(false);
  ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
}

// The rig's station residual (hand_eye with several cameras): camera k's T_camk_target = T_cam0_camk^-1 (S X)^-1 Z,
// written here with the Pose algebra (eye_in_hand S = T_base_tool, X = T_tool_cam0, Z = T_base_target; eye_to_hand
// T_camk_target = T_cam0_camk^-1 X^-1 T_base_tool Z with X = T_base_cam0, Z = T_tool_target) and projected by
// OpenCV; every layout (station constant or a variable, camera 0 or k, either rig) gives the known offsets.
struct RigLayoutCase {
  bool station_variable, eye_to_hand, camera_pose;
};
const RigLayoutCase kRigLayouts[] = {{false, false, false}, {false, false, true}, {true, false, false},
                                     {true, false, true},   {false, true, true},  {true, true, true}};

// X and Z of the case's rig (the eye-to-hand pair: the camera 1.2 m from the base, the target on the tool).
void RigPoses(bool eye_to_hand, Pose* X, Pose* Z) {
  if (!eye_to_hand) {
    *X = kToolCam;
    *Z = BaseTarget();
    return;
  }
  const Pose T_cam_target = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  *X = Pose::FromRotVec(Eigen::Vector3d(2.5, 0.3, 0.2), Eigen::Vector3d(1.2, 0.1, 0.6));
  *Z = kBaseTool.Inverse() * *X * T_cam_target;  // T_tool_target
}

ceres::CostFunction* RigCost(const RigLayoutCase& lc, TargetCorners tc, bool warped, Params* p, const Pose& X,
                             const Pose& Z) {
  RigStationResidual::Layout layout;
  layout.station_variable = lc.station_variable;
  layout.eye_to_hand = lc.eye_to_hand;
  layout.camera_pose = lc.camera_pose;
  layout.warped = warped;
  if (lc.station_variable) p->AddPose(kBaseTool);
  p->AddPose(X);
  p->AddPose(Z);
  if (lc.camera_pose) p->AddPose(kCam0Cam1);
  p->AddIntrinsics();
  if (warped) p->AddVector({kWarp[0], kWarp[1]});
  return RigStationResidual::Create(std::move(tc), lc.eye_to_hand ? kBaseTool.Inverse() : kBaseTool, layout);
}

Pose RigCameraTarget(const RigLayoutCase& lc, const Pose& X, const Pose& Z) {
  const Pose T_0t = lc.eye_to_hand ? X.Inverse() * kBaseTool * Z : (kBaseTool * X).Inverse() * Z;
  return lc.camera_pose ? kCam0Cam1.Inverse() * T_0t : T_0t;
}

TEST(RigStationResidual, KnownOffsetThroughEveryLayoutOfTheChain) {
  const auto pts = BoardPoints();
  for (const RigLayoutCase& lc : kRigLayouts) {
    SCOPED_TRACE(::testing::Message() << "station variable " << lc.station_variable << ", eye_to_hand "
                                      << lc.eye_to_hand << ", camera k " << lc.camera_pose);
    Pose X, Z;
    RigPoses(lc.eye_to_hand, &X, &Z);
    std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, RigCameraTarget(lc, X, Z));
    for (size_t j = 0; j < uv.size(); ++j) uv[j] -= Offset(j);
    Params p;
    std::unique_ptr<ceres::CostFunction> cf(
        RigCost(lc, MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{}), false, &p, X, Z));
    ASSERT_EQ(cf->num_residuals(), 2 * static_cast<int>(pts.size()));
    ASSERT_EQ(cf->parameter_block_sizes().size(), p.values.size());
    ExpectKnownOffsets(Residual(*cf, &p), pts.size(), 1e-8);
  }
}

// On a warped board, camera 0 at a constant eye-in-hand station is WarpedStationResidual's rows exactly; the
// Jacobians of every block of every layout, flat and warped, no loss and Huber, against central differences.
TEST(RigStationResidual, WarpedLayoutIsTheWarpedStationResidualAndEveryJacobianMatches) {
  const auto pts = BoardPoints();
  BoardWarp extent;
  ASSERT_TRUE(BoardWarp::Of(pts, &extent));
  {
    Pose X, Z;
    RigPoses(false, &X, &Z);
    const std::vector<Eigen::Vector2d> uv = BentPixelsForJacobians(pts, extent, RigCameraTarget(kRigLayouts[0], X, Z));
    TargetCorners tc = MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{LossType::kHuber, 1.0});
    tc.extent = extent;
    Params p, q;
    std::unique_ptr<ceres::CostFunction> rig(RigCost(kRigLayouts[0], tc, true, &p, X, Z));
    std::unique_ptr<ceres::CostFunction> one(WarpedStationResidual::Create(tc, kBaseTool));
    q.AddPose(X);
    q.AddPose(Z);
    q.AddIntrinsics();
    q.AddVector({kWarp[0], kWarp[1]});
    EXPECT_LT((Residual(*rig, &p) - Residual(*one, &q)).cwiseAbs().maxCoeff(), 1e-12);
  }
  for (const RigLayoutCase& lc : kRigLayouts)
    for (bool warped : {false, true})
      for (LossType loss : {LossType::kNone, LossType::kHuber}) {
        SCOPED_TRACE(::testing::Message() << "station variable " << lc.station_variable << ", eye_to_hand "
                                          << lc.eye_to_hand << ", camera k " << lc.camera_pose << ", warped "
                                          << warped << ", " << LossName(loss));
        Pose X, Z;
        RigPoses(lc.eye_to_hand, &X, &Z);
        const std::vector<Eigen::Vector2d> uv = BentPixelsForJacobians(pts, extent, RigCameraTarget(lc, X, Z));
        TargetCorners tc = MakeTargetCorners(LensModel::kPinholeRadTan, pts, uv, kSigmaPx, RobustLoss{loss, 1.0});
        tc.extent = extent;
        Params p;
        std::unique_ptr<ceres::CostFunction> cf(RigCost(lc, tc, warped, &p, X, Z));
        ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
      }
}

// A station's robot rows alone: the controller reports R_meas = R_i Exp(-phi), p_meas = p_i - dp, so the rows are
// phi / sigma_rot and dp / sigma_pos; they are MeasuredStationResidual's last six; the Jacobian matches.
TEST(StationMeasurementResidual, RowsAreTheMeasurementErrorOverSigmaAndItsJacobianMatches) {
  const Eigen::Vector3d phi(0.004, -0.002, 0.003), dp(0.001, 0.002, -0.0015);
  const Pose meas(kBaseTool.q * ExpQ(Eigen::Vector3d(-phi)), kBaseTool.p - dp);
  const double s_rot = 0.002, s_pos = 0.0005;
  std::unique_ptr<ceres::CostFunction> cf(StationMeasurementResidual::Create(meas, s_rot, s_pos));
  ASSERT_EQ(cf->num_residuals(), 6);
  Params p;
  p.AddPose(kBaseTool);
  const Eigen::VectorXd r = Residual(*cf, &p);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r[k], phi[k] / s_rot, 1e-9) << k;
    EXPECT_NEAR(r[3 + k], dp[k] / s_pos, 1e-9) << k;
  }
  const auto pts = BoardPoints();
  const std::vector<Eigen::Vector2d> uv = OpenCvPixels(pts, (kBaseTool * kToolCam).Inverse() * BaseTarget());
  std::unique_ptr<ceres::CostFunction> whole(
      MeasuredStationResidual::Create(LensModel::kPinholeRadTan, pts, uv, meas, kSigmaPx, s_rot, s_pos, RobustLoss{}));
  Params q;
  q.AddPose(kBaseTool);
  q.AddPose(kToolCam);
  q.AddPose(BaseTarget());
  q.AddIntrinsics();
  EXPECT_LT((Residual(*whole, &q).tail<6>() - r).cwiseAbs().maxCoeff(), 1e-12);
  ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
}

// A refined corner (target_points): corner j of the board, its target point moved in the plane by a known offset d,
// the pixel OpenCV's projection of the moved (and, with a warp, first bent) point less Offset(j): the rows are
// Offset(j) / sigma, for camera 0 and for camera k through T_cam0_camk, flat and warped. Without the offset the same
// corner is off by the offset's parallax.
TEST(RefinedCornerResidual, KnownOffsetOfThePointInEveryLayout) {
  const auto pts = BoardPoints();
  BoardWarp extent;
  ASSERT_TRUE(BoardWarp::Of(pts, &extent));
  const Pose T_0t = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  const double w[2] = {0.0015, -0.001};
  for (bool camera_k : {false, true})
    for (bool warped : {false, true}) {
      SCOPED_TRACE(std::string(camera_k ? "camera k" : "camera 0") + (warped ? ", warped" : ", flat"));
      for (size_t j : {0u, 7u, 13u, 19u}) {
        const Eigen::Vector2d d(0.0011 * (j % 3) - 0.0008, 0.0006 - 0.0004 * (j % 2));  // m
        Eigen::Vector3d moved = warped ? Eigen::Vector3d(extent.Bend(pts[j], w)) : pts[j];
        moved.x() += d.x();
        moved.y() += d.y();
        const Pose T_ct = camera_k ? kCam0Cam1.Inverse() * T_0t : T_0t;
        const Eigen::Vector2d uv = OpenCvPixels({moved}, T_ct)[0] - Offset(j);
        RefinedCorner rc{LensModel::kPinholeRadTan, pts[j], uv, 1.0 / kSigmaPx, RobustLoss{}, extent};
        std::unique_ptr<ceres::CostFunction> cf(RefinedCornerResidual::Create(rc, camera_k, warped));
        ASSERT_EQ(cf->num_residuals(), 2);
        Params p;
        p.AddPose(T_0t);
        if (camera_k) p.AddPose(kCam0Cam1);
        p.AddIntrinsics();
        if (warped) p.AddVector({w[0], w[1]});
        p.AddVector({d.x(), d.y()});
        const Eigen::VectorXd r = Residual(*cf, &p);
        EXPECT_NEAR(r[0], Offset(j).x() / kSigmaPx, 1e-8) << j;
        EXPECT_NEAR(r[1], Offset(j).y() / kSigmaPx, 1e-8) << j;
        p.values.back() = {0.0, 0.0};
        EXPECT_GT((Residual(*cf, &p) - r).norm(), 0.5) << j;  // a millimetre at 0.5 m: about a pixel, 2 sigma
      }
    }
}

TEST(RefinedCornerResidual, JacobiansMatchCentralDifferencesInEveryLayout) {
  const auto pts = BoardPoints();
  BoardWarp extent;
  ASSERT_TRUE(BoardWarp::Of(pts, &extent));
  const Pose T_0t = Pose::FromRotVec(Eigen::Vector3d(0.2, -0.25, 0.1), Eigen::Vector3d(-0.05, -0.04, 0.5));
  const std::vector<Eigen::Vector2d> uv = BentPixelsForJacobians(pts, extent, T_0t);
  for (LossType loss : {LossType::kNone, LossType::kHuber})
    for (bool camera_k : {false, true})
      for (bool warped : {false, true})
        for (size_t j : {3u, 15u}) {  // within 1 sigma, and 7 sigma off (beyond Huber's kink)
          SCOPED_TRACE(std::string(LossName(loss)) + (camera_k ? ", camera k" : ", camera 0") +
                       (warped ? ", warped" : ", flat") + ", corner " + std::to_string(j));
          RefinedCorner rc{LensModel::kPinholeRadTan, pts[j], uv[j], 1.0 / kSigmaPx, RobustLoss{loss, 1.0}, extent};
          std::unique_ptr<ceres::CostFunction> cf(RefinedCornerResidual::Create(rc, camera_k, warped));
          Params p;
          p.AddPose(camera_k ? kCam0Cam1 * T_0t : T_0t);
          if (camera_k) p.AddPose(kCam0Cam1);
          p.AddIntrinsics();
          if (warped) p.AddVector({kWarp[0], kWarp[1]});
          p.AddVector({0.0004, -0.0007});
          ExpectTangentJacobiansMatch(*cf, &p, 2e-5);
        }
}

// The refined points' gauge: a common shift of every offset gives rows 0-1 (its mean over 1e-6 m), a turn in the
// plane about the points' mean row 2 and a stretch about it row 3 (each as its displacement at rho, the points' RMS
// distance from their mean); an offset pattern with none of the three gives 0. Linear: its Jacobian is exact.
TEST(RefinedPointsGauge, ShiftTurnAndStretchEachInItsRowAndTheJacobianMatches) {
  const auto pts = BoardPoints();
  const int n = static_cast<int>(pts.size());
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& X : pts) mean += X.head<2>();
  mean /= n;
  double rho2 = 0;
  for (const auto& X : pts) rho2 += (X.head<2>() - mean).squaredNorm();
  const double rho = std::sqrt(rho2 / n);
  RefinedPointsGauge g(pts);
  ASSERT_EQ(g.num_residuals(), 4);
  ASSERT_EQ(static_cast<int>(g.parameter_block_sizes().size()), n);
  const auto rows = [&](const std::function<Eigen::Vector2d(const Eigen::Vector2d&)>& offset) {
    Params p;
    for (const auto& X : pts) {
      const Eigen::Vector2d d = offset(X.head<2>() - mean);
      p.AddVector({d.x(), d.y()});
    }
    return Residual(g, &p);
  };
  const double s = RefinedPointsGauge::kSigma;
  Eigen::VectorXd r = rows([](const Eigen::Vector2d&) { return Eigen::Vector2d(3e-6, -2e-6); });
  EXPECT_LT((r - Eigen::Vector4d(3e-6 / s, -2e-6 / s, 0, 0)).cwiseAbs().maxCoeff(), 1e-9);
  const double a = 1e-4;  // rad: the turn moves each point by a (-y, x)
  r = rows([&](const Eigen::Vector2d& x) { return Eigen::Vector2d(-a * x.y(), a * x.x()); });
  EXPECT_LT((r - Eigen::Vector4d(0, 0, a * rho / s, 0)).cwiseAbs().maxCoeff(), 1e-9);
  const double k = 2e-4;  // a stretch by 1 + k
  r = rows([&](const Eigen::Vector2d& x) { return Eigen::Vector2d(k * x.x(), k * x.y()); });
  EXPECT_LT((r - Eigen::Vector4d(0, 0, 0, k * rho / s)).cwiseAbs().maxCoeff(), 1e-9);
  // A bow along x (d_x = c (x~^2 - mean x~^2), the board's columns pushed out and in) has no mean, no turn and no
  // stretch on a board symmetric about its mean.
  double mx2 = 0;
  for (const auto& X : pts) mx2 += (X.x() - mean.x()) * (X.x() - mean.x());
  mx2 /= n;
  r = rows([&](const Eigen::Vector2d& x) { return Eigen::Vector2d(0.05 * (x.x() * x.x() - mx2), 0.0); });
  EXPECT_GT(0.05 * mx2, 1e-6);  // the bow itself is of micrometres and more
  EXPECT_LT(r.cwiseAbs().maxCoeff(), 1e-9);
  Params p;
  for (int j = 0; j < n; ++j) p.AddVector({1e-4 * std::sin(j), 2e-4 * std::cos(3 * j)});
  ExpectTangentJacobiansMatch(g, &p, 1e-6);
}

}  // namespace
}  // namespace rigcal
