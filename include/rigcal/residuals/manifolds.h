// Manifolds for the solver's parameter blocks.
//
// LeftQuaternionManifold: a unit quaternion stored as Eigen's (x, y, z, w)
// with a full-angle left perturbation, Plus(q, phi) = Exp(phi) * q, so that
// the tangent-space covariance is that of DESIGN.md's phi in
// R = Exp(phi) * R_hat (Ceres' own quaternion manifolds use half the angle).
//   PlusJacobian at phi = 0 (4x3):  d(xyz)/dphi = 0.5 (w I - [v]x),  dw/dphi = -0.5 v^T
//   MinusJacobian at y = x (3x4):   2 [ (w I + [v]x) | -v ]
#pragma once

#include <ceres/manifold.h>

#include <Eigen/Core>

#include "rigcal/core/lie.h"

namespace rigcal {

class LeftQuaternionManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    const Eigen::Quaterniond q = QuatFromArray(x);
    const Eigen::Quaterniond r = (ExpQ(Eigen::Vector3d(delta[0], delta[1], delta[2])) * q).normalized();
    x_plus_delta[0] = r.x();
    x_plus_delta[1] = r.y();
    x_plus_delta[2] = r.z();
    x_plus_delta[3] = r.w();
    return true;
  }

  bool PlusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> J(jacobian);
    const Eigen::Vector3d v(x[0], x[1], x[2]);
    const double w = x[3];
    J.topRows<3>() = 0.5 * (w * Eigen::Matrix3d::Identity() - Hat(v));
    J.row(3) = -0.5 * v.transpose();
    return true;
  }

  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    const Eigen::Vector3d d = LogQ(Eigen::Quaterniond(QuatFromArray(y) * QuatFromArray(x).conjugate()));
    y_minus_x[0] = d.x();
    y_minus_x[1] = d.y();
    y_minus_x[2] = d.z();
    return true;
  }

  bool MinusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> J(jacobian);
    const Eigen::Vector3d v(x[0], x[1], x[2]);
    const double w = x[3];
    J.leftCols<3>() = 2.0 * (w * Eigen::Matrix3d::Identity() + Hat(v));
    J.col(3) = -2.0 * v;
    return true;
  }
};

}  // namespace rigcal
