// The closed-form quaternion Jacobians (core/lie_jacobians.h) against autodiff of lie.h's templates and Eigen's
// products: every branch (ExpQ's and LogQ's series near zero, LogQ's sign flip), unit and non-unit quaternions.
#include "rigcal/core/lie_jacobians.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

namespace rigcal {
namespace {

template <int N>
using Jet = ceres::Jet<double, N>;

// Entry-wise agreement to 1e-12 of the larger of 1 and the matrix's largest entry.
template <typename A, typename B>
void ExpectNear(const A& analytic, const B& reference, const char* what, int trial) {
  const double scale = std::max(1.0, reference.cwiseAbs().maxCoeff());
  for (int r = 0; r < reference.rows(); ++r)
    for (int c = 0; c < reference.cols(); ++c)
      EXPECT_NEAR(analytic(r, c), reference(r, c), 1e-12 * scale) << what << " trial " << trial << " (" << r << ", " << c << ")";
}

// The values and derivatives of R jets: value (R) and Jacobian (R x N).
template <int R, int N>
void SplitJets(const Jet<N>* j, Eigen::Matrix<double, R, 1>* value, Eigen::Matrix<double, R, N>* jac) {
  for (int r = 0; r < R; ++r) {
    (*value)[r] = j[r].a;
    jac->row(r) = j[r].v.transpose();
  }
}

Eigen::Vector4d RandomQuat(std::mt19937* rng, double scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector4d q(n(*rng), n(*rng), n(*rng), n(*rng));
  return scale * q.normalized();
}

TEST(LieJacobians, RotateMatchesAutodiffOfEigensRotation) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector4d q = RandomQuat(&rng, trial % 2 ? 1.0 : 1.3);
    const Eigen::Vector3d v(n(rng), n(rng), n(rng));
    for (bool transpose : {false, true}) {
      Jet<4> qj[4];
      for (int i = 0; i < 4; ++i) qj[i] = Jet<4>(q[i], i);
      Mat3<Jet<4>> R = QuatFromArray(qj).toRotationMatrix();
      if (transpose) R.transposeInPlace();
      const Vec3<Jet<4>> ref = R * v.cast<Jet<4>>();
      Mat34d J;
      const Eigen::Vector3d out = RotateWithJacobian(q.data(), v, transpose, &J);
      Eigen::Vector3d rv;
      Mat34d rJ;
      SplitJets(ref.data(), &rv, &rJ);
      ExpectNear(out, rv, "value", trial);
      ExpectNear(J, rJ, "jacobian", trial);
    }
  }
}

TEST(LieJacobians, QuaternionProductMatricesAreEigensProduct) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector4d a = RandomQuat(&rng, 0.7 + 0.1 * trial), b = RandomQuat(&rng, 1.0);
    const Eigen::Vector4d ab = QuatProduct(a, b);
    const Eigen::Quaterniond e = QuatFromArray(a.data()) * QuatFromArray(b.data());
    ExpectNear(ab, Eigen::Vector4d(e.x(), e.y(), e.z(), e.w()), "product", trial);
    ExpectNear(QuatLeft(a) * b, ab, "left", trial);
    ExpectNear(QuatRight(b) * a, ab, "right", trial);
  }
}

TEST(LieJacobians, ExpAndLogMatchAutodiffOnEveryBranch) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    // Angles from 1e-10 rad (the series branches) to 3 rad; odd trials' quaternions have w < 0 (LogQ's flip) and
    // every third is off the unit sphere.
    const double angle = trial % 4 == 0 ? 1e-10 : trial % 4 == 1 ? 1e-5 : trial % 4 == 2 ? 0.4 : 3.0;
    const Eigen::Vector3d phi = angle * Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    Jet<3> pj[3];
    for (int i = 0; i < 3; ++i) pj[i] = Jet<3>(phi[i], i);
    const Quat<Jet<3>> e = ExpQ(Vec3<Jet<3>>(pj[0], pj[1], pj[2]));
    const Jet<3> ej[4] = {e.x(), e.y(), e.z(), e.w()};
    Eigen::Vector4d ev;
    Mat43d eJ, J43;
    SplitJets(ej, &ev, &eJ);
    const Eigen::Vector4d q = ExpQWithJacobian(phi, &J43);
    ExpectNear(q, ev, "exp", trial);
    ExpectNear(J43, eJ, "exp jacobian", trial);

    const Eigen::Vector4d ql = (trial % 2 ? -1.0 : 1.0) * (trial % 3 == 0 ? 1.2 : 1.0) * q;
    Jet<4> qj[4];
    for (int i = 0; i < 4; ++i) qj[i] = Jet<4>(ql[i], i);
    const Vec3<Jet<4>> l = LogQ(QuatFromArray(qj));
    Eigen::Vector3d lv;
    Mat34d lJ, J34;
    SplitJets(l.data(), &lv, &lJ);
    const Eigen::Vector3d phi_back = LogQWithJacobian(ql, &J34);
    ExpectNear(phi_back, lv, "log", trial);
    ExpectNear(J34, lJ, "log jacobian", trial);
    if (trial % 3 != 0 && angle < 3.0) ExpectNear(phi_back, phi, "log of exp", trial);
  }
}

}  // namespace
}  // namespace rigcal
