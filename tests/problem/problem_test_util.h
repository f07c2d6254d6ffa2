// Shared by the problem layer's tests on small hand-built problems (information_test, lm_test).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "rigcal/core/lie.h"

namespace rigcal {
namespace problem_test {

// A rotation seen directly: r = (q_c * Z - w) / sigma (fixes the gauge between q_c and the poses or knots).
struct DirectObservation {
  Eigen::Vector3d Z, w;
  double sigma;
  template <typename T>
  bool operator()(const T* qc, T* r) const {
    const Vec3<T> e = QuatFromArray(qc) * Z.cast<T>();
    for (int a = 0; a < 3; ++a) r[a] = (e[a] - T(w[a])) / T(sigma);
    return true;
  }
};

// A quaternion into a parameter block (x, y, z, w).
inline void SetQuat(const Eigen::Quaterniond& q, double* d) { d[0] = q.x(), d[1] = q.y(), d[2] = q.z(), d[3] = q.w(); }

}  // namespace problem_test
}  // namespace rigcal
