// Uniform cumulative cubic B-spline on SO(3) x R^3 (the tool trajectory
// T_base_tool(t), t on the robot clock), templated on the scalar.
//
// Reference: Kim, Kim, Shin, "A General Construction Scheme for Unit
// Quaternion Curves with Simple High Order Derivatives", SIGGRAPH 1995; body
// rates by the recursion of Sommer, Usenko, Schubert, Demmel, Cremers,
// "Efficient Derivative Computation for Cumulative B-Splines on Lie Groups",
// CVPR 2020.
//
// Knots k = 0..K-1 at times t0 + (k - 1) dt. Segment i covers
// [t0 + i dt, t0 + (i + 1) dt) and uses knots i..i+3; u = (t - t0)/dt - i.
// Cumulative basis (cubic):
//   B1(u) = (5 + 3u - 3u^2 + u^3)/6,  B2(u) = (1 + 3u + 3u^2 - 2u^3)/6,  B3(u) = u^3/6
// Position: p(t) = p_i + sum_{j=1..3} Bj(u) (p_{i+j} - p_{i+j-1})
// Rotation: R(t) = R_i * prod_{j=1..3} A_j,  A_j = Exp(Bj(u) d_j),  d_j = Log(R_{i+j-1}^T R_{i+j})
// Body angular velocity / acceleration (tool frame), with b_j = Bj(u):
//   w_0 = 0,  w_j = A_j^T w_{j-1} + b_j' d_j
//   alpha_0 = 0,  alpha_j = A_j^T alpha_{j-1} + b_j'' d_j + (A_j^T w_{j-1}) x (b_j' d_j)
// (' = d/dt = (1/dt) d/du). The segment index is chosen by the caller and held
// fixed while Ceres runs; u may then leave [0, 1) slightly (the segment's
// polynomial is extended), and the solver re-checks the segments afterwards.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"

namespace rigcal {

// A segment uses four consecutive knots of 6 tangent coordinates each (rotation, position): whatever a residual at
// one time measures meets 24 consecutive knot columns, the band of the information the banded solvers eliminate.
constexpr int kSplineBand = 4 * 6;

template <typename T>
struct SplineSample {
  Quat<T> q;       // R_base_tool
  Vec3<T> p;       // p_base_tool
  Vec3<T> v;       // d/dt p (base)
  Vec3<T> a;       // d2/dt2 p (base)
  Vec3<T> w;       // angular velocity, tool frame
  Vec3<T> alpha;   // angular acceleration, tool frame
};

// Cumulative basis values and their first two u-derivatives, j = 1..3 -> index 0..2.
template <typename T>
void CumulativeBasis(const T& u, T b[3], T db[3], T ddb[3]) {
  const T u2 = u * u, u3 = u2 * u;
  b[0] = (T(5) + T(3) * u - T(3) * u2 + u3) / T(6);
  b[1] = (T(1) + T(3) * u + T(3) * u2 - T(2) * u3) / T(6);
  b[2] = u3 / T(6);
  db[0] = (T(3) - T(6) * u + T(3) * u2) / T(6);
  db[1] = (T(3) + T(6) * u - T(6) * u2) / T(6);
  db[2] = u2 / T(2);
  ddb[0] = (T(-6) + T(6) * u) / T(6);
  ddb[1] = (T(6) - T(12) * u) / T(6);
  ddb[2] = u;
}

// The rotation part of a segment from the first knot q0 and the relative rotations d_j = Log(q_j^-1 q_j+1):
// R(u) = q0 Exp(b_0 d_0) Exp(b_1 d_1) Exp(b_2 d_2), with the angular velocity and acceleration in the tool frame
// by the recursion w_j = A_j^T w_j-1 + b'_j d_j, alpha_j = A_j^T alpha_j-1 + b''_j d_j + (A_j^T w_j-1) x b'_j d_j
// (b' and b'' per second: the u-derivatives times idt). derivatives: 0 orientation only, 1 also w, 2 also alpha.
template <typename T>
void RotationRecursion(const Quat<T>& q0, const Vec3<T> d[3], const T b[3], const T db[3], const T ddb[3],
                       const T& idt, int derivatives, Quat<T>* q, Vec3<T>* w_out, Vec3<T>* alpha_out) {
  Quat<T> r = q0;
  Vec3<T> w = Vec3<T>::Zero(), al = Vec3<T>::Zero();
  for (int j = 0; j < 3; ++j) {
    const Quat<T> A = ExpQ(Vec3<T>(b[j] * d[j]));
    r = r * A;
    if (derivatives >= 1) {
      const Quat<T> At = A.conjugate();
      const Vec3<T> wr = At * w;
      const Vec3<T> dd = (db[j] * idt) * d[j];
      if (derivatives >= 2) al = At * al + (ddb[j] * idt * idt) * d[j] + wr.cross(dd);
      w = wr + dd;
    }
  }
  *q = r;
  *w_out = w;
  *alpha_out = al;
}

// Evaluates one segment. q[k]: knot quaternion (x, y, z, w) arrays, p[k]: knot
// positions, k = 0..3; u: segment parameter; inv_dt = 1/dt.
// derivatives: 0 pose only, 1 also v and w, 2 also a and alpha.
template <typename T>
void EvaluateSplineSegment(const T* const q[4], const T* const p[4], const T& u, double inv_dt, int derivatives,
                           SplineSample<T>* s) {
  T b[3], db[3], ddb[3];
  CumulativeBasis(u, b, db, ddb);
  const T idt(inv_dt);
  // Position.
  Eigen::Map<const Vec3<T>> p0(p[0]);
  s->p = p0;
  s->v.setZero();
  s->a.setZero();
  for (int j = 0; j < 3; ++j) {
    const Vec3<T> dp = Eigen::Map<const Vec3<T>>(p[j + 1]) - Eigen::Map<const Vec3<T>>(p[j]);
    s->p += b[j] * dp;
    if (derivatives >= 1) s->v += (db[j] * idt) * dp;
    if (derivatives >= 2) s->a += (ddb[j] * idt * idt) * dp;
  }
  // Rotation.
  Vec3<T> d[3];
  for (int j = 0; j < 3; ++j) d[j] = LogQ(Quat<T>(QuatFromArray(q[j]).conjugate() * QuatFromArray(q[j + 1])));
  RotationRecursion(QuatFromArray(q[0]), d, b, db, ddb, idt, derivatives, &s->q, &s->w, &s->alpha);
}

// A spline held in doubles (the solver's trajectory parameters).
struct PoseSpline {
  double t0 = 0.0;  // start of segment 0 (robot clock, s)
  double dt = 0.1;  // knot spacing, s
  std::vector<Eigen::Vector4d> q;  // knot quaternions (x, y, z, w), unit
  std::vector<Eigen::Vector3d> p;  // knot positions, m

  int num_knots() const { return static_cast<int>(q.size()); }
  int num_segments() const { return num_knots() - 3; }
  double t_end() const { return t0 + num_segments() * dt; }
  // Segment index and u for time t; false when t is outside [t0, t_end).
  bool Locate(double t, int* segment, double* u) const {
    const double s = (t - t0) / dt;
    int i = static_cast<int>(std::floor(s));
    if (i < 0 || i >= num_segments()) {
      // t_end itself belongs to the last segment.
      if (i == num_segments() && s - i < 1e-9) i = num_segments() - 1;
      else return false;
    }
    *segment = i;
    *u = s - i;
    return true;
  }
  SplineSample<double> Evaluate(double t, int derivatives = 2) const {
    int i = 0;
    double u = 0.0;
    if (!Locate(t, &i, &u)) {
      i = t < t0 ? 0 : num_segments() - 1;
      u = (t - t0) / dt - i;
    }
    const double* qs[4] = {q[i].data(), q[i + 1].data(), q[i + 2].data(), q[i + 3].data()};
    const double* ps[4] = {p[i].data(), p[i + 1].data(), p[i + 2].data(), p[i + 3].data()};
    SplineSample<double> s;
    EvaluateSplineSegment(qs, ps, u, 1.0 / dt, derivatives, &s);
    return s;
  }
  Pose PoseAt(double t) const {
    const auto s = Evaluate(t, 0);
    return Pose(s.q, s.p);
  }
};

}  // namespace rigcal
