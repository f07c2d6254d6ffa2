// Tests of the lens models (models/camera.h): hand-computed values, and
// agreement with OpenCV's projectPoints (pinhole-radtan) and
// fisheye::projectPoints (equidistant) on random points.
#include "rigcal/models/camera.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

namespace rigcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Projects with the model; ASSERTs success.
Eigen::Vector2d ProjectOk(LensModel m, const double* intr, const Eigen::Vector3d& X) {
  double uv[2] = {NAN, NAN};
  EXPECT_TRUE(Project(m, intr, X, uv));
  return Eigen::Vector2d(uv[0], uv[1]);
}

TEST(CameraProject, PinholeWithoutDistortionIsFocalTimesRatioPlusCentre) {
  const double intr[kNumIntrinsics] = {500, 400, 320, 240, 0, 0, 0, 0, 0};
  // x = 0.1/2 = 0.05, y = -0.2/2 = -0.1: u = 320 + 500*0.05 = 345, v = 240 - 400*0.1 = 200.
  const Eigen::Vector2d uv = ProjectOk(LensModel::kPinholeRadTan, intr, Eigen::Vector3d(0.1, -0.2, 2.0));
  EXPECT_NEAR(uv.x(), 345.0, 1e-12);
  EXPECT_NEAR(uv.y(), 200.0, 1e-12);
  // The optical axis maps to the principal point, for any distance.
  const Eigen::Vector2d c = ProjectOk(LensModel::kPinholeRadTan, intr, Eigen::Vector3d(0, 0, 7.0));
  EXPECT_NEAR(c.x(), 320.0, 1e-12);
  EXPECT_NEAR(c.y(), 240.0, 1e-12);
}

TEST(CameraProject, PinholeDistortionTermsMatchHandComputedValues) {
  const Eigen::Vector3d X(0.1, -0.2, 2.0);  // x = 0.05, y = -0.1, r2 = 0.0125
  {
    // k1 = 0.1: radial = 1.00125 -> xd = 0.0500625, yd = -0.100125.
    const double intr[kNumIntrinsics] = {500, 400, 320, 240, 0.1, 0, 0, 0, 0};
    const Eigen::Vector2d uv = ProjectOk(LensModel::kPinholeRadTan, intr, X);
    EXPECT_NEAR(uv.x(), 320 + 500 * 0.0500625, 1e-12);
    EXPECT_NEAR(uv.y(), 240 - 400 * 0.100125, 1e-12);
  }
  {
    // k2 = 1, k3 = 10: radial = 1 + 0.0125^2 + 10 * 0.0125^3 = 1.00017578125.
    const double intr[kNumIntrinsics] = {500, 400, 320, 240, 0, 1.0, 0, 0, 10.0};
    const Eigen::Vector2d uv = ProjectOk(LensModel::kPinholeRadTan, intr, X);
    EXPECT_NEAR(uv.x(), 320 + 500 * 0.05 * 1.00017578125, 1e-12);
    EXPECT_NEAR(uv.y(), 240 - 400 * 0.1 * 1.00017578125, 1e-12);
  }
  {
    // p1 = 0.01: xd = x + 2 p1 x y = 0.0499, yd = y + p1 (r2 + 2 y^2) = -0.099675.
    const double intr[kNumIntrinsics] = {500, 400, 320, 240, 0, 0, 0.01, 0, 0};
    const Eigen::Vector2d uv = ProjectOk(LensModel::kPinholeRadTan, intr, X);
    EXPECT_NEAR(uv.x(), 320 + 500 * 0.0499, 1e-12);
    EXPECT_NEAR(uv.y(), 240 - 400 * 0.099675, 1e-12);
  }
  {
    // p2 = 0.01: xd = x + p2 (r2 + 2 x^2) = 0.050175, yd = y + 2 p2 x y = -0.1001.
    const double intr[kNumIntrinsics] = {500, 400, 320, 240, 0, 0, 0, 0.01, 0};
    const Eigen::Vector2d uv = ProjectOk(LensModel::kPinholeRadTan, intr, X);
    EXPECT_NEAR(uv.x(), 320 + 500 * 0.050175, 1e-12);
    EXPECT_NEAR(uv.y(), 240 - 400 * 0.1001, 1e-12);
  }
}

TEST(CameraProject, EquidistantMatchesHandComputedValues) {
  // Point at 45 deg off axis: r = 1, theta = pi/4.
  const Eigen::Vector3d X(2.0, 0.0, 2.0);
  {
    const double intr[kNumIntrinsics] = {300, 310, 640, 480, 0, 0, 0, 0, 0};
    const Eigen::Vector2d uv = ProjectOk(LensModel::kEquidistant, intr, X);
    EXPECT_NEAR(uv.x(), 640 + 300 * kPi / 4, 1e-12);
    EXPECT_NEAR(uv.y(), 480.0, 1e-12);
  }
  {
    // k1 = 0.1, k4 = 0.01: theta_d = th (1 + 0.1 th^2 + 0.01 th^8).
    const double intr[kNumIntrinsics] = {300, 310, 640, 480, 0.1, 0, 0, 0.01, 0};
    const double th = kPi / 4;
    const double thd = th * (1 + 0.1 * th * th + 0.01 * std::pow(th, 8));
    const Eigen::Vector2d uv = ProjectOk(LensModel::kEquidistant, intr, X);
    EXPECT_NEAR(uv.x(), 640 + 300 * thd, 1e-12);
    EXPECT_NEAR(uv.y(), 480.0, 1e-12);
  }
  {
    // Along y at 60 deg: r = tan(60 deg), theta = pi/3; v = cy + fy * pi/3.
    const double intr[kNumIntrinsics] = {300, 310, 640, 480, 0, 0, 0, 0, 0};
    const Eigen::Vector2d uv = ProjectOk(LensModel::kEquidistant, intr, Eigen::Vector3d(0, std::sqrt(3.0), 1.0));
    EXPECT_NEAR(uv.x(), 640.0, 1e-12);
    EXPECT_NEAR(uv.y(), 480 + 310 * kPi / 3, 1e-12);
  }
  // On the axis (the r -> 0 branch): the principal point.
  const double intr[kNumIntrinsics] = {300, 310, 640, 480, 0.1, 0.02, 0.003, 0.0004, 0};
  const Eigen::Vector2d c = ProjectOk(LensModel::kEquidistant, intr, Eigen::Vector3d(0, 0, 3));
  EXPECT_NEAR(c.x(), 640.0, 1e-12);
  EXPECT_NEAR(c.y(), 480.0, 1e-12);
}

TEST(CameraProject, PinholeRadTanMatchesOpenCvProjectPoints) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    const double intr[kNumIntrinsics] = {
        500 + 100 * uni(rng), 500 + 100 * uni(rng), 320 + 20 * uni(rng), 240 + 20 * uni(rng),
        0.2 * uni(rng),       0.1 * uni(rng),       0.002 * uni(rng),   0.002 * uni(rng),
        0.05 * uni(rng)};
    std::vector<cv::Point3d> pts;
    for (int i = 0; i < 50; ++i) pts.emplace_back(0.6 * uni(rng), 0.5 * uni(rng), 1.0 + 0.5 * (uni(rng) + 1));
    const cv::Matx33d K(intr[0], 0, intr[2], 0, intr[1], intr[3], 0, 0, 1);
    const std::vector<double> dist = {intr[4], intr[5], intr[6], intr[7], intr[8]};
    std::vector<cv::Point2d> ref;
    cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, ref);
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d X(pts[i].x, pts[i].y, pts[i].z);
      const Eigen::Vector2d uv = ProjectOk(LensModel::kPinholeRadTan, intr, X);
      EXPECT_NEAR(uv.x(), ref[i].x, 1e-9);
      EXPECT_NEAR(uv.y(), ref[i].y, 1e-9);
    }
  }
}

TEST(CameraProject, EquidistantMatchesOpenCvFisheyeProjectPoints) {
  std::mt19937 rng(32);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    const double intr[kNumIntrinsics] = {
        300 + 50 * uni(rng), 300 + 50 * uni(rng), 640 + 20 * uni(rng), 480 + 20 * uni(rng),
        0.1 * uni(rng),      0.05 * uni(rng),     0.01 * uni(rng),     0.005 * uni(rng),
        0.0};
    std::vector<cv::Point3d> pts;
    // Up to about 63 deg off axis.
    for (int i = 0; i < 50; ++i) pts.emplace_back(1.4 * uni(rng), 1.4 * uni(rng), 1.0);
    for (auto& p : pts) p *= 0.5 + 0.5 * (uni(rng) + 1);
    const cv::Matx33d K(intr[0], 0, intr[2], 0, intr[1], intr[3], 0, 0, 1);
    const cv::Vec4d D(intr[4], intr[5], intr[6], intr[7]);
    std::vector<cv::Point2d> ref;
    cv::fisheye::projectPoints(pts, ref, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d X(pts[i].x, pts[i].y, pts[i].z);
      const Eigen::Vector2d uv = ProjectOk(LensModel::kEquidistant, intr, X);
      EXPECT_NEAR(uv.x(), ref[i].x, 1e-9);
      EXPECT_NEAR(uv.y(), ref[i].y, 1e-9);
    }
  }
}

TEST(CameraProject, PointBehindOrOnTheCameraPlaneIsRejected) {
  const double intr[kNumIntrinsics] = {500, 500, 320, 240, 0.1, 0.01, 0.001, 0.001, 0.0};
  for (LensModel m : {LensModel::kPinholeRadTan, LensModel::kEquidistant}) {
    for (const Eigen::Vector3d& X :
         {Eigen::Vector3d(0.1, 0.2, -1.0), Eigen::Vector3d(0, 0, -1e-3), Eigen::Vector3d(0.3, 0.1, 0.0),
          Eigen::Vector3d(0.3, 0.1, 1e-7)}) {
      double uv[2] = {-7.0, -7.0};
      EXPECT_FALSE(Project(m, intr, X, uv)) << LensModelName(m) << " " << X.transpose();
      EXPECT_EQ(uv[0], -7.0);  // left unset
      EXPECT_EQ(uv[1], -7.0);
    }
    // A custom minimum depth.
    double uv[2];
    EXPECT_FALSE(Project(m, intr, Eigen::Vector3d(0, 0, 0.05), uv, 0.1));
    EXPECT_TRUE(Project(m, intr, Eigen::Vector3d(0, 0, 0.15), uv, 0.1));
  }
}

TEST(CameraProject, JetProjectionMatchesDoubleAndCentralDifferences) {
  using J = ceres::Jet<double, 3>;
  std::mt19937 rng(33);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const double intr[kNumIntrinsics] = {520, 510, 330, 250, -0.2, 0.05, 0.001, -0.002, 0.01};
  const double intr_eq[kNumIntrinsics] = {300, 305, 640, 480, 0.05, -0.01, 0.003, -0.001, 0};
  J ij[kNumIntrinsics], ieq[kNumIntrinsics];
  for (int k = 0; k < kNumIntrinsics; ++k) {
    ij[k] = J(intr[k]);
    ieq[k] = J(intr_eq[k]);
  }
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d X(0.5 * uni(rng), 0.5 * uni(rng), 1.5 + 0.5 * uni(rng));
    const Vec3<J> Xj(J(X.x(), 0), J(X.y(), 1), J(X.z(), 2));
    for (int m = 0; m < 2; ++m) {
      const LensModel model = m == 0 ? LensModel::kPinholeRadTan : LensModel::kEquidistant;
      const double* in = m == 0 ? intr : intr_eq;
      J uvj[2];
      ASSERT_TRUE(Project(model, m == 0 ? ij : ieq, Xj, uvj));
      const Eigen::Vector2d uv = ProjectOk(model, in, X);
      EXPECT_NEAR(uvj[0].a, uv.x(), 1e-12);
      EXPECT_NEAR(uvj[1].a, uv.y(), 1e-12);
      for (int c = 0; c < 3; ++c) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d[c] = 1e-6;
        const Eigen::Vector2d fd = (ProjectOk(model, in, X + d) - ProjectOk(model, in, X - d)) / 2e-6;
        EXPECT_NEAR(uvj[0].v[c], fd.x(), 1e-5 * (1 + std::abs(fd.x())));
        EXPECT_NEAR(uvj[1].v[c], fd.y(), 1e-5 * (1 + std::abs(fd.y())));
      }
    }
  }
}

// ProjectWithJacobian against autodiff of Project over the point and the intrinsics at once (1e-10 of each row's
// scale), for both models, off the axis, near it and exactly on it (equidistant's series branch), with
// distortion terms of both signs; and its rejection of points behind the camera as Project's.
TEST(CameraProject, ClosedFormJacobiansMatchAutodiffOfProject) {
  using J = ceres::Jet<double, 3 + kNumIntrinsics>;
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 60; ++trial) {
    const LensModel model = trial % 2 ? LensModel::kEquidistant : LensModel::kPinholeRadTan;
    double intr[kNumIntrinsics] = {500 + 50 * uni(rng), 505 + 50 * uni(rng), 640 + 5 * uni(rng), 480 + 5 * uni(rng)};
    for (int k = 4; k < kNumIntrinsics; ++k) intr[k] = 0.1 * uni(rng);
    const double spread = trial % 6 < 2 ? 0.6 : trial % 6 < 4 ? 1e-5 : 0.0;
    const Eigen::Vector3d X(spread * uni(rng), spread * uni(rng), 1.0 + 0.5 * uni(rng));
    J Xj[3], ij[kNumIntrinsics];
    for (int c = 0; c < 3; ++c) Xj[c] = J(X[c], c);
    for (int k = 0; k < kNumIntrinsics; ++k) ij[k] = J(intr[k], 3 + k);
    J uvj[2];
    ASSERT_TRUE(Project(model, ij, Vec3<J>(Xj[0], Xj[1], Xj[2]), uvj));
    double uv[2], dX[6], dI[2 * kNumIntrinsics];
    ASSERT_TRUE(ProjectWithJacobian(model, intr, X, uv, dX, dI));
    for (int r = 0; r < 2; ++r) {
      EXPECT_NEAR(uv[r], uvj[r].a, 1e-12 * std::abs(uvj[r].a));
      const double scale = uvj[r].v.cwiseAbs().maxCoeff();
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(dX[3 * r + c], uvj[r].v[c], 1e-10 * scale) << trial << " " << r << " " << c;
      for (int k = 0; k < kNumIntrinsics; ++k)
        EXPECT_NEAR(dI[kNumIntrinsics * r + k], uvj[r].v[3 + k], 1e-10 * scale) << trial << " " << r << " k" << k;
    }
  }
  const double intr[kNumIntrinsics] = {500, 500, 640, 480, 0, 0, 0, 0, 0};
  double uv[2], dX[6], dI[2 * kNumIntrinsics];
  EXPECT_FALSE(ProjectWithJacobian(LensModel::kPinholeRadTan, intr, Eigen::Vector3d(0.1, 0.1, -1.0), uv, dX, dI));
  EXPECT_FALSE(ProjectWithJacobian(LensModel::kEquidistant, intr, Eigen::Vector3d(0.1, 0.1, 0.0), uv, dX, dI));
}

}  // namespace
}  // namespace rigcal
