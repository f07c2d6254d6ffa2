// SO(3) helpers templated on the scalar (double or ceres::Jet).
//
// Conventions (DESIGN.md): quaternions are Eigen's (x, y, z, w) in memory.
// Exp/Log use the full rotation angle: Exp(phi) rotates by |phi| about
// phi/|phi|. Rotation uncertainty is stated for phi in the left perturbation
// R = Exp(phi) * R_hat.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace rigcal {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;
template <typename T>
using Quat = Eigen::Quaternion<T>;

template <typename T>
Mat3<T> Hat(const Vec3<T>& v) {
  Mat3<T> m;
  m << T(0), -v.z(), v.y(), v.z(), T(0), -v.x(), -v.y(), v.x(), T(0);
  return m;
}

// Quaternion of the rotation vector phi (full angle). Smooth at phi = 0.
template <typename T>
Quat<T> ExpQ(const Vec3<T>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = phi.squaredNorm();
  T w, k;
  if (theta2 > T(1e-16)) {
    const T theta = sqrt(theta2);
    w = cos(theta * T(0.5));
    k = sin(theta * T(0.5)) / theta;
  } else {
    w = T(1) - theta2 / T(8);
    k = T(0.5) - theta2 / T(48);
  }
  return Quat<T>(w, k * phi.x(), k * phi.y(), k * phi.z());
}

// Rotation vector (full angle, |phi| <= pi) of a unit quaternion.
template <typename T>
Vec3<T> LogQ(const Quat<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  Quat<T> q = q_in;
  if (q.w() < T(0)) q.coeffs() = -q.coeffs();
  const Vec3<T> v = q.vec();
  const T n2 = v.squaredNorm();
  if (n2 > T(1e-16)) {
    const T n = sqrt(n2);
    return v * (T(2) * atan2(n, q.w()) / n);
  }
  // atan2(n, w)/n = (1/w) (1 - n^2/(3 w^2)) + O(n^4)
  return v * (T(2) / q.w() * (T(1) - n2 / (T(3) * q.w() * q.w())));
}

template <typename T>
Mat3<T> ExpR(const Vec3<T>& phi) {
  return ExpQ(phi).toRotationMatrix();
}

// Rotation vector of the rotation matrix R (double only).
inline Eigen::Vector3d LogR(const Eigen::Matrix3d& R) { return LogQ(Eigen::Quaterniond(R).normalized()); }

// Map a quaternion stored as (x, y, z, w) in a raw array.
template <typename T>
Quat<T> QuatFromArray(const T* xyzw) {
  return Quat<T>(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
}

// Left-perturbation error of an estimate against the truth:
// phi with R_true = Exp(phi) * R_est.
inline Eigen::Vector3d RotationErrorLeft(const Eigen::Quaterniond& q_true, const Eigen::Quaterniond& q_est) {
  return LogQ(Eigen::Quaterniond(q_true * q_est.conjugate()).normalized());
}

}  // namespace rigcal
