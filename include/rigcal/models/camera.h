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

}  // namespace rigcal
