// Camera lens models, templated on the scalar for autodiff.
//
// Intrinsics block layout (9 doubles, always):
//   pinhole-radtan (OpenCV's order): [fx, fy, cx, cy, k1, k2, p1, p2, k3]
//   equidistant (Kannala-Brandt / OpenCV fisheye): [fx, fy, cx, cy, k1, k2, k3, k4, unused]
// Pixel convention: (0, 0) is the centre of the upper-left pixel (OpenCV).
//
// pinhole-radtan: x = X/Z, y = Y/Z, r2 = x^2 + y^2,
//   radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx xd + cx, v = fy yd + cy
// equidistant: r = |(x, y)|, theta = atan(r),
//   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//   (xd, yd) = (theta_d / r) (x, y).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include "rigcal/core/lie.h"

namespace rigcal {

enum class LensModel { kPinholeRadTan, kEquidistant };

constexpr int kNumIntrinsics = 9;

inline LensModel LensModelFromString(const std::string& s) {
  return s == "equidistant" ? LensModel::kEquidistant : LensModel::kPinholeRadTan;
}
inline const char* LensModelName(LensModel m) {
  return m == LensModel::kEquidistant ? "equidistant" : "pinhole-radtan";
}
// Names of the intrinsics entries (DESIGN.md scalar names without "camera.").
inline const char* IntrinsicName(LensModel m, int i) {
  static const char* kRadTan[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  static const char* kEqui[] = {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4", "unused"};
  return m == LensModel::kEquidistant ? kEqui[i] : kRadTan[i];
}

// Projects a point in the camera frame. Returns false when it is behind the
// camera (Z <= min_depth); uv is then left unset.
template <typename T>
bool Project(LensModel model, const T* intr, const Vec3<T>& point_in_cam, T* uv, double min_depth = 1e-6) {
  using std::atan;
  using std::sqrt;
  if (point_in_cam.z() <= T(min_depth)) return false;
  const T x = point_in_cam.x() / point_in_cam.z();
  const T y = point_in_cam.y() / point_in_cam.z();
  T xd, yd;
  if (model == LensModel::kPinholeRadTan) {
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (intr[4] + r2 * (intr[5] + r2 * intr[8]));
    xd = x * radial + T(2) * intr[6] * x * y + intr[7] * (r2 + T(2) * x * x);
    yd = y * radial + intr[6] * (r2 + T(2) * y * y) + T(2) * intr[7] * x * y;
  } else {
    const T r2 = x * x + y * y;
    if (r2 < T(1e-16)) {
      xd = x;
      yd = y;
    } else {
      const T r = sqrt(r2);
      const T th = atan(r);
      const T th2 = th * th;
      const T thd = th * (T(1) + th2 * (intr[4] + th2 * (intr[5] + th2 * (intr[6] + th2 * intr[7]))));
      const T s = thd / r;
      xd = x * s;
      yd = y * s;
    }
  }
  uv[0] = intr[0] * xd + intr[2];
  uv[1] = intr[1] * yd + intr[3];
  return true;
}

// Project() on doubles with its Jacobians in closed form: duv_dX (2 x 3, row-major) w.r.t. the point in the camera
// frame and duv_dintr (2 x kNumIntrinsics, row-major) w.r.t. the intrinsics block; the same figures as autodiff of
// Project (tests/models/camera_test.cc), including equidistant's branch at the optical axis.
inline bool ProjectWithJacobian(LensModel model, const double* intr, const Eigen::Vector3d& X, double* uv,
                                double* duv_dX, double* duv_dintr, double min_depth = 1e-6) {
  if (X.z() <= min_depth) return false;
  const double iz = 1.0 / X.z();
  const double x = X.x() * iz, y = X.y() * iz;
  const double r2 = x * x + y * y;
  double xd, yd, dxd[2], dyd[2];  // d(xd, yd) / d(x, y)
  double* di = duv_dintr;
  std::fill(di, di + 2 * kNumIntrinsics, 0.0);
  const double fx = intr[0], fy = intr[1];
  if (model == LensModel::kPinholeRadTan) {
    const double k1 = intr[4], k2 = intr[5], p1 = intr[6], p2 = intr[7], k3 = intr[8];
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double drad = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);  // d radial / d r2
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    const double cross = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
    dxd[0] = radial + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x;
    dxd[1] = cross;
    dyd[0] = cross;
    dyd[1] = radial + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x;
    const double r4 = r2 * r2, r6 = r4 * r2;
    // [fx fy cx cy k1 k2 p1 p2 k3]
    di[4] = fx * x * r2, di[5] = fx * x * r4, di[6] = fx * 2.0 * x * y, di[7] = fx * (r2 + 2.0 * x * x);
    di[8] = fx * x * r6;
    double* dv = di + kNumIntrinsics;
    dv[4] = fy * y * r2, dv[5] = fy * y * r4, dv[6] = fy * (r2 + 2.0 * y * y), dv[7] = fy * 2.0 * x * y;
    dv[8] = fy * y * r6;
  } else if (r2 < 1e-16) {
    xd = x, yd = y;
    dxd[0] = 1.0, dxd[1] = 0.0, dyd[0] = 0.0, dyd[1] = 1.0;
  } else {
    const double r = std::sqrt(r2), th = std::atan(r), th2 = th * th;
    const double k1 = intr[4], k2 = intr[5], k3 = intr[6], k4 = intr[7];
    const double thd = th * (1.0 + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4))));
    const double dthd = 1.0 + th2 * (3.0 * k1 + th2 * (5.0 * k2 + th2 * (7.0 * k3 + th2 * 9.0 * k4)));
    const double s = thd / r;
    const double ds_dr = (dthd / (1.0 + r2) * r - thd) / r2;
    xd = x * s, yd = y * s;
    dxd[0] = s + ds_dr * x * x / r, dxd[1] = ds_dr * x * y / r;
    dyd[0] = ds_dr * x * y / r, dyd[1] = s + ds_dr * y * y / r;
    double thp = th * th2 / r;  // d s / d k_i = th^(2i+1) / r
    double* dv = di + kNumIntrinsics;
    for (int i = 0; i < 4; ++i, thp *= th2) {
      di[4 + i] = fx * x * thp;
      dv[4 + i] = fy * y * thp;
    }
  }
  uv[0] = fx * xd + intr[2];
  uv[1] = fy * yd + intr[3];
  di[0] = xd, di[2] = 1.0;
  di[kNumIntrinsics + 1] = yd, di[kNumIntrinsics + 3] = 1.0;
  // d(x, y)/dX = [iz 0 -x iz; 0 iz -y iz]
  const double du[2] = {fx * dxd[0], fx * dxd[1]}, dv[2] = {fy * dyd[0], fy * dyd[1]};
  duv_dX[0] = du[0] * iz, duv_dX[1] = du[1] * iz, duv_dX[2] = -(du[0] * x + du[1] * y) * iz;
  duv_dX[3] = dv[0] * iz, duv_dX[4] = dv[1] * iz, duv_dX[5] = -(dv[0] * x + dv[1] * y) * iz;
  return true;
}

}  // namespace rigcal
