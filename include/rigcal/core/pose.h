// A rigid transform T_a_b: p_a = q_a_b * p_b + p_a_b (DESIGN.md naming).
#pragma once

#include <vector>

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

// The mean of poses (not empty): quaternions summed with their signs aligned to the first and normalised (the
// chordal mean for rotations close together), translations averaged.
inline Pose MeanPose(const std::vector<Pose>& poses) {
  Eigen::Vector4d qs = Eigen::Vector4d::Zero();
  Eigen::Vector3d ps = Eigen::Vector3d::Zero();
  const Eigen::Vector4d q0 = poses.front().q.coeffs();
  for (const Pose& T : poses) {
    const Eigen::Vector4d q = T.q.coeffs();
    qs += q.dot(q0) < 0 ? Eigen::Vector4d(-q) : q;
    ps += T.p;
  }
  return Pose(Eigen::Quaterniond(qs[3], qs[0], qs[1], qs[2]).normalized(), ps / static_cast<double>(poses.size()));
}

}  // namespace rigcal
