// Robust losses applied per measurement inside a residual block.
//
// One Ceres block serves several measurements (all corners of an image, the
// gyro and accelerometer triads of one IMU sample), but an outlier is one
// corner or one triad, so the loss is applied to each measurement's whitened
// vector r (s = |r|^2) by rescaling it: r' = sqrt(rho(s) / s) r, so that
// |r'|^2 = rho(s). Huber (scale c): rho = s for s <= c^2, 2 c sqrt(s) - c^2
// beyond (r' = r exactly for inliers). Cauchy: rho = c^2 log(1 + s / c^2).
#pragma once

#include <cmath>
#include <string>

namespace rigcal {

enum class LossType { kNone, kHuber, kCauchy };

struct RobustLoss {
  LossType type = LossType::kNone;
  double scale = 3.0;  // in sigmas of the whitened residual

  // Rescales r[0..n-1] in place.
  template <typename T>
  void Apply(T* r, int n) const {
    if (type == LossType::kNone) return;
    using std::log;
    using std::sqrt;
    T s = T(0);
    for (int i = 0; i < n; ++i) s += r[i] * r[i];
    const double c2 = scale * scale;
    T factor;
    if (type == LossType::kHuber) {
      if (s <= T(c2)) return;
      const T ss = sqrt(s);
      factor = sqrt((T(2 * scale) * ss - T(c2)) / s);
    } else {
      if (s < T(1e-12 * c2)) return;
      factor = sqrt(T(c2) * log(T(1) + s / T(c2)) / s);
    }
    for (int i = 0; i < n; ++i) r[i] *= factor;
  }

  // True when a whitened squared norm s lies beyond the inlier region.
  bool IsOutlier(double s) const { return type != LossType::kNone && s > scale * scale; }
};

inline const char* LossName(LossType t) {
  return t == LossType::kHuber ? "huber" : t == LossType::kCauchy ? "cauchy" : "none";
}

}  // namespace rigcal
