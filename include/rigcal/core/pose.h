// A rigid transform T_a_b: p_a = q_a_b * p_b + p_a_b (DESIGN.md naming).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "rigcal/core/lie.h"

namespace rigcal {

struct Pose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();

  Pose() = default;
  Pose(const Eigen::Quaterniond& q_in, const Eigen::Vector3d& p_in) : q(q_in.normalized()), p(p_in) {}

  Pose operator*(const Pose& o) const { return Pose(q * o.q, q * o.p + p); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return q * x + p; }
  Pose Inverse() const {
    const Eigen::Quaterniond qi = q.conjugate();
    return Pose(qi, -(qi * p));
  }
  Eigen::Matrix3d R() const { return q.toRotationMatrix(); }
  // Rotation vector (full angle) of the rotation part.
  Eigen::Vector3d RotVec() const { return LogQ(q); }
  static Pose FromRotVec(const Eigen::Vector3d& rv, const Eigen::Vector3d& t) { return Pose(ExpQ(rv), t); }
};

// Interpolation between two poses: slerp on rotation, linear on position.
inline Pose Interpolate(const Pose& a, const Pose& b, double s) {
  return Pose(a.q.slerp(s, b.q), (1.0 - s) * a.p + s * b.p);
}

}  // namespace rigcal
