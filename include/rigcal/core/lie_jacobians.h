// Closed-form Jacobians of the quaternion operations the cost functions chain (lie.h's, on doubles), with respect
// to the quaternions' four stored entries (x y z w), as autodiff of lie.h's templates gives them: the same
// branches, valid for any quaternion, unit or not (tests/core/lie_jacobians_test.cc compares them with Jets).
#pragma once

#include <cmath>

#include "rigcal/core/lie.h"

namespace rigcal {

using Mat34d = Eigen::Matrix<double, 3, 4>;
using Mat43d = Eigen::Matrix<double, 4, 3>;
using Mat44d = Eigen::Matrix<double, 4, 4>;

// R(q) v, or R(q)^T v when transpose, for Eigen's polynomial R of q = (x y z w) (toRotationMatrix, and
// Quaternion * vector): R v = v + 2 w (u x v) + 2 (u (u.v) - |u|^2 v), u = (x, y, z); the transpose flips the sign
// of w's term. J: the derivative w.r.t. q's entries; the derivative w.r.t. v is the matrix R(q) (or its transpose).
inline Eigen::Vector3d RotateWithJacobian(const double* q, const Eigen::Vector3d& v, bool transpose, Mat34d* J) {
  const Eigen::Vector3d u(q[0], q[1], q[2]);
  const double w = transpose ? -q[3] : q[3];
  const Eigen::Vector3d uxv = u.cross(v);
  const double uv = u.dot(v);
  Eigen::Matrix3d Ju = 2.0 * (uv * Eigen::Matrix3d::Identity() + u * v.transpose() - 2.0 * v * u.transpose());
  Ju -= (2.0 * w) * Hat<double>(v);
  J->leftCols<3>() = Ju;
  J->col(3) = (transpose ? -2.0 : 2.0) * uxv;
  return v + (2.0 * w) * uxv + 2.0 * (u * uv - u.squaredNorm() * v);
}

// The product a * b (Eigen's Hamilton product, (x y z w) vectors) as a matrix on b: a * b = QuatLeft(a) b.
inline Mat44d QuatLeft(const Eigen::Vector4d& a) {
  Mat44d M;
  M << a[3], -a[2], a[1], a[0],  //
      a[2], a[3], -a[0], a[1],   //
      -a[1], a[0], a[3], a[2],   //
      -a[0], -a[1], -a[2], a[3];
  return M;
}

// ... and as a matrix on a: a * b = QuatRight(b) a.
inline Mat44d QuatRight(const Eigen::Vector4d& b) {
  Mat44d M;
  M << b[3], b[2], -b[1], b[0],  //
      -b[2], b[3], b[0], b[1],   //
      b[1], -b[0], b[3], b[2],   //
      -b[0], -b[1], -b[2], b[3];
  return M;
}

inline Eigen::Vector4d QuatProduct(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const Eigen::Quaterniond r = QuatFromArray(a.data()) * QuatFromArray(b.data());
  return Eigen::Vector4d(r.x(), r.y(), r.z(), r.w());
}

// ExpQ(phi) as (x y z w) and its 4 x 3 Jacobian, both branches of ExpQ.
inline Eigen::Vector4d ExpQWithJacobian(const Eigen::Vector3d& phi, Mat43d* J) {
  const double theta2 = phi.squaredNorm();
  double w, k;
  if (theta2 > 1e-16) {
    const double theta = std::sqrt(theta2), h = 0.5 * theta, s = std::sin(h), c = std::cos(h);
    w = c;
    k = s / theta;
    const double dk = (0.5 * c * theta - s) / (theta2 * theta);  // (dk/dtheta) / theta
    J->topRows<3>() = k * Eigen::Matrix3d::Identity() + dk * phi * phi.transpose();
    J->row(3) = (-0.5 * k) * phi.transpose();
  } else {
    w = 1.0 - theta2 / 8.0;
    k = 0.5 - theta2 / 48.0;
    J->topRows<3>() = k * Eigen::Matrix3d::Identity() - phi * phi.transpose() / 24.0;
    J->row(3) = -0.25 * phi.transpose();
  }
  return Eigen::Vector4d(k * phi.x(), k * phi.y(), k * phi.z(), w);
}

// LogQ of q = (x y z w) and its 3 x 4 Jacobian, both branches and the sign flip of LogQ.
inline Eigen::Vector3d LogQWithJacobian(const Eigen::Vector4d& q_in, Mat34d* J) {
  const double sign = q_in[3] < 0.0 ? -1.0 : 1.0;
  const Eigen::Vector4d q = sign * q_in;
  const Eigen::Vector3d v = q.head<3>();
  const double w = q[3], n2 = v.squaredNorm();
  double f;
  if (n2 > 1e-16) {
    const double n = std::sqrt(n2), at = std::atan2(n, w), den = n2 + w * w;
    f = 2.0 * at / n;
    const double df_dn = 2.0 * (w * n / den - at) / n2;
    J->leftCols<3>() = f * Eigen::Matrix3d::Identity() + (df_dn / n) * v * v.transpose();
    J->col(3) = (-2.0 / den) * v;
  } else {
    f = 2.0 / w * (1.0 - n2 / (3.0 * w * w));
    J->leftCols<3>() = f * Eigen::Matrix3d::Identity() - (4.0 / (3.0 * w * w * w)) * v * v.transpose();
    J->col(3) = (-2.0 / (w * w) + 2.0 * n2 / (w * w * w * w)) * v;
  }
  *J *= sign;
  return f * v;
}

}  // namespace rigcal
