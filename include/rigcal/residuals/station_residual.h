// Corner residuals of the static problems (camera_only, hand_eye): one residual block per image, all of the
// image's corners projected from one camera-from-target pose.
//
// Parameter layouts: a pose T_a_b as two blocks q (x y z w, Eigen's order) and p (m); intrinsics[0..8] in the layout
// of models/camera.h (pinhole + radial-tangential: fx fy cx cy k1 k2 p1 p2 k3; equidistant: fx fy cx cy k1..k4, 0).
//
// Corner j of the image, seen at uv_j, target point X_j (target frame, m):
//   u_j = Project(intrinsics, R_cam_target X_j + p_cam_target),
//   r_j = (u_j - uv_j) / sigma_px   (2 rows), then the robust loss on each corner's 2-vector (robust.h).
#pragma once

#include <ceres/ceres.h>
#include <ceres/dynamic_autodiff_cost_function.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/models/camera.h"
#include "rigcal/residuals/camera_from_target.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

// A planar target (z = 0 in its frame) bent as mrcal's board warp (calobject_warp) bends it: a paraboloid along
// each of the target's axes,
//   z = w_x (1 - x_r^2) + w_y (1 - y_r^2),   x_r = (x - x_mid) / x_half,  y_r = (y - y_mid) / y_half,
// x_r, y_r in [-1, 1] over the target's extent (the bounding box of all of its points, not only those one image
// sees); w_x, w_y (m) the sag of the middle of the board along z (the target's z = x cross y, away from a camera
// that sees its printed face) against its edges. Flat: w = 0.
struct BoardWarp {
  double x_mid = 0, inv_x_half = 0, y_mid = 0, inv_y_half = 0;

  // The extent of a planar target's points; false (and a flat extent) when they do not span both axes.
  static bool Of(const std::vector<Eigen::Vector3d>& target_points, BoardWarp* w) {
    *w = BoardWarp{};
    if (target_points.empty()) return false;
    Eigen::Vector3d lo = target_points[0], hi = target_points[0];
    for (const auto& p : target_points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    if (!(hi.x() - lo.x() > 0) || !(hi.y() - lo.y() > 0)) return false;
    w->x_mid = 0.5 * (lo.x() + hi.x());
    w->inv_x_half = 2.0 / (hi.x() - lo.x());
    w->y_mid = 0.5 * (lo.y() + hi.y());
    w->inv_y_half = 2.0 / (hi.y() - lo.y());
    return true;
  }

  // The bent point: (x, y, z + w_x (1 - x_r^2) + w_y (1 - y_r^2)).
  template <typename T>
  Vec3<T> Bend(const Eigen::Vector3d& X, const T* w) const {
    const double xr = (X.x() - x_mid) * inv_x_half, yr = (X.y() - y_mid) * inv_y_half;
    return Vec3<T>(T(X.x()), T(X.y()), T(X.z()) + w[0] * (1.0 - xr * xr) + w[1] * (1.0 - yr * yr));
  }
};

// The corners of one image and their whitening, shared by the three residuals below: operator() gives the
// whitened corner rows above from a camera-from-target pose (q_ct, p_ct); false when a point does not project
// (behind the camera).
// With a board warp (`warp`, 2 entries, m; null: a flat target), the target's point j is bent off its plane as
// mrcal's calobject_warp bends a board (BoardWarp below).
struct TargetCorners {
  LensModel lens = LensModel::kPinholeRadTan;
  std::vector<Eigen::Vector3d> points;  // target frame, m
  std::vector<Eigen::Vector2d> uv;      // px
  double inv_sigma = 1.0;               // 1 / sigma_px
  RobustLoss loss;
  BoardWarp extent;                     // the target's extent, for a warp

  int rows() const { return 2 * static_cast<int>(points.size()); }

  template <typename T>
  bool operator()(const Quat<T>& q_ct, const Vec3<T>& p_ct, const T* intrinsics, T* r,
                  const T* warp = nullptr) const {
    for (size_t j = 0; j < points.size(); ++j) {
      const Vec3<T> x_cam = q_ct * (warp ? extent.Bend(points[j], warp) : Vec3<T>(points[j].cast<T>())) + p_ct;
      T uvp[2];
      if (!Project(lens, intrinsics, x_cam, uvp)) return false;
      r[2 * j] = (uvp[0] - T(uv[j].x())) * T(inv_sigma);
      r[2 * j + 1] = (uvp[1] - T(uv[j].y())) * T(inv_sigma);
      loss.Apply(r + 2 * j, 2);
    }
    return true;
  }
};

inline TargetCorners MakeTargetCorners(LensModel lens,
                                       std::vector<Eigen::Vector3d> points,
                                       std::vector<Eigen::Vector2d> uv,
                                       double sigma_px,
                                       RobustLoss loss) {
  return TargetCorners{lens, std::move(points), std::move(uv), 1.0 / sigma_px, loss, BoardWarp{}};
}

// The autodiff cost of a functor F built on `corners` alone (2 rows per corner), parameter blocks of sizes N...
template <class F, int... N>
ceres::CostFunction* CornerCost(TargetCorners corners) {
  const int m = corners.rows();
  return new ceres::AutoDiffCostFunction<F, ceres::DYNAMIC, N...>(new F(std::move(corners)), m);
}

// A flat residual F on a warped board (BoardWarp): F's parameter blocks, then the warp's 2 entries (m); its rows are
// F::Evaluate(blocks..., warp, r), F's rows with the target bent by the warp.
template <class F>
struct WarpedResidual {
  explicit WarpedResidual(F flat) : flat_(std::move(flat)) {}

  template <typename... A>
  bool operator()(A... blocks_warp_r) const {
    return flat_.Evaluate(blocks_warp_r...);
  }

  F flat_;
};

// The autodiff cost of `flat` on a warped board, parameter blocks of sizes N... (the warp's 2 last), `rows` rows.
template <class F, int... N>
ceres::CostFunction* WarpedCost(F flat, int rows) {
  return new ceres::AutoDiffCostFunction<WarpedResidual<F>, ceres::DYNAMIC, N...>(
      new WarpedResidual<F>(std::move(flat)), rows);
}

// The robot side S of the hand-eye chain from the station's T_base_tool (a variable): itself, or its inverse for
// eye_to_hand (StationResidual below).
template <typename T>
void StationSide(const T* q_bt, const T* p_bt, bool eye_to_hand, Quat<T>* q_s, Vec3<T>* p_s) {
  const Quat<T> q = QuatFromArray(q_bt);
  const Vec3<T> p(p_bt[0], p_bt[1], p_bt[2]);
  *q_s = eye_to_hand ? q.conjugate() : q;
  *p_s = eye_to_hand ? Vec3<T>(-(q.conjugate() * p)) : p;
}

// Camera k's view of the target from camera 0's and camera k's pose in camera 0:
//   T_camk_target = T_cam0_camk^-1 T_cam0_target  (R = R_0k^T R_0t, p = R_0k^T (p_0t - p_0k)), in place.
template <typename T>
void CameraKFromCamera0(const T* q_0k, const T* p_0k, Quat<T>* q_ct, Vec3<T>* p_ct) {
  const Quat<T> q_k0 = QuatFromArray(q_0k).conjugate();
  *p_ct = q_k0 * (*p_ct - Vec3<T>(p_0k[0], p_0k[1], p_0k[2]));
  *q_ct = q_k0 * *q_ct;
}

// camera_only: the image's own board pose T_cam_target_i is the unknown.
// Parameters: q_cam_target (4), p_cam_target (3), intrinsics (9). Residuals: 2 per corner.
struct BoardPoseResidual {
  explicit BoardPoseResidual(TargetCorners corners) : corners_(std::move(corners)) {}

  template <typename T>
  bool operator()(const T* q_ct, const T* p_ct, const T* intrinsics, T* r) const {
    return Evaluate(q_ct, p_ct, intrinsics, static_cast<const T*>(nullptr), r);
  }

  // The rows with the target bent by `warp` (null: flat).
  template <typename T>
  bool Evaluate(const T* q_ct, const T* p_ct, const T* intrinsics, const T* warp, T* r) const {
    return corners_(QuatFromArray(q_ct), Vec3<T>(p_ct[0], p_ct[1], p_ct[2]), intrinsics, r, warp);
  }

  static ceres::CostFunction* Create(LensModel lens,
                                     std::vector<Eigen::Vector3d> points,
                                     std::vector<Eigen::Vector2d> uv,
                                     double sigma_px,
                                     RobustLoss loss) {
    return CornerCost<BoardPoseResidual, 4, 3, 9>(MakeTargetCorners(lens, std::move(points), std::move(uv), sigma_px, loss));
  }

  TargetCorners corners_;
};

// camera_only with several cameras: the board pose is that of camera 0 at the instant, T_cam0_target_i, and camera
// k sees it through its pose relative to camera 0:
//   T_camk_target = T_cam0_camk^-1 T_cam0_target_i  (R = R_0k^T R_0t, p = R_0k^T (p_0t - p_0k)).
// Parameters: q_cam0_target (4), p_cam0_target (3), q_cam0_camk (4), p_cam0_camk (3), camera k's intrinsics (9).
// Residuals: 2 per corner.
struct RigBoardPoseResidual {
  explicit RigBoardPoseResidual(TargetCorners corners) : corners_(std::move(corners)) {}

  template <typename T>
  bool operator()(const T* q_0t, const T* p_0t, const T* q_0k, const T* p_0k, const T* intrinsics, T* r) const {
    return Evaluate(q_0t, p_0t, q_0k, p_0k, intrinsics, static_cast<const T*>(nullptr), r);
  }

  // The rows with the target bent by `warp` (null: flat).
  template <typename T>
  bool Evaluate(const T* q_0t, const T* p_0t, const T* q_0k, const T* p_0k, const T* intrinsics, const T* warp,
                T* r) const {
    Quat<T> q_ct = QuatFromArray(q_0t);
    Vec3<T> p_ct(p_0t[0], p_0t[1], p_0t[2]);
    CameraKFromCamera0(q_0k, p_0k, &q_ct, &p_ct);
    return corners_(q_ct, p_ct, intrinsics, r, warp);
  }

  static ceres::CostFunction* Create(LensModel lens,
                                     std::vector<Eigen::Vector3d> points,
                                     std::vector<Eigen::Vector2d> uv,
                                     double sigma_px,
                                     RobustLoss loss) {
    return CornerCost<RigBoardPoseResidual, 4, 3, 4, 3, 9>(
        MakeTargetCorners(lens, std::move(points), std::move(uv), sigma_px, loss));
  }

  TargetCorners corners_;
};

// camera_only on a warped board (BoardWarp): BoardPoseResidual with the warp's 2 entries (m) as a last block.
struct WarpedBoardPoseResidual {
  static ceres::CostFunction* Create(TargetCorners corners) {
    const int m = corners.rows();
    return WarpedCost<BoardPoseResidual, 4, 3, 9, 2>(BoardPoseResidual(std::move(corners)), m);
  }
};

// RigBoardPoseResidual on a warped board: the warp's 2 entries (m) as a last block.
struct WarpedRigBoardPoseResidual {
  static ceres::CostFunction* Create(TargetCorners corners) {
    const int m = corners.rows();
    return WarpedCost<RigBoardPoseResidual, 4, 3, 4, 3, 9, 2>(RigBoardPoseResidual(std::move(corners)), m);
  }
};

// camera_only with the target's points refined in its plane (target_points: estimate): one corner, its target point
// X_j moved by the offset d_j = (d_x, d_y) (m, target frame, in the target's plane) that the solve estimates,
//   u_j = Project(intrinsics, R_cam_target (Bend(X_j) + (d_x, d_y, 0)) + p_cam_target),
//   r_j = (u_j - uv_j) / sigma_px, then the robust loss on the 2-vector.
// A warp bends the nominal point (the offsets are a millimetre on a board of decimetres: the bend's change with
// them is below a micrometre). One residual block per corner: each point's offset is its own 2-entry block.
struct RefinedCorner {
  LensModel lens = LensModel::kPinholeRadTan;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // nominal, target frame, m
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();     // px
  double inv_sigma = 1.0;                           // 1 / sigma_px
  RobustLoss loss;
  BoardWarp extent;  // the target's extent, for a warp

  // The rows from camera 0's T_cam0_target (q_0t, p_0t), camera k's pose in camera 0 (q_0k, p_0k; null: camera 0),
  // the intrinsics, the warp (null: flat) and the point's offset d (2).
  template <typename T>
  bool Rows(const T* q_0t, const T* p_0t, const T* q_0k, const T* p_0k, const T* intrinsics, const T* warp,
            const T* d, T* r) const {
    Quat<T> q_ct = QuatFromArray(q_0t);
    Vec3<T> p_ct(p_0t[0], p_0t[1], p_0t[2]);
    if (q_0k) CameraKFromCamera0(q_0k, p_0k, &q_ct, &p_ct);
    Vec3<T> X = warp ? extent.Bend(point, warp) : Vec3<T>(point.cast<T>());
    X.x() += d[0];
    X.y() += d[1];
    T uvp[2];
    if (!Project(lens, intrinsics, Vec3<T>(q_ct * X + p_ct), uvp)) return false;
    r[0] = (uvp[0] - T(uv.x())) * T(inv_sigma);
    r[1] = (uvp[1] - T(uv.y())) * T(inv_sigma);
    loss.Apply(r, 2);
    return true;
  }
};

// The four layouts of a refined corner, parameter blocks in this order:
//   q_cam0_target (4), p_cam0_target (3), [q_cam0_camk (4), p_cam0_camk (3) for camera k > 0], intrinsics (9),
//   [warp (2), m, on a warped board], the point's offset (2, m). Residuals: 2.
struct RefinedCornerResidual {
  struct Cam0 {
    RefinedCorner c;
    template <typename T>
    bool operator()(const T* q, const T* p, const T* in, const T* d, T* r) const {
      return c.Rows<T>(q, p, nullptr, nullptr, in, nullptr, d, r);
    }
  };
  struct Cam0Warped {
    RefinedCorner c;
    template <typename T>
    bool operator()(const T* q, const T* p, const T* in, const T* w, const T* d, T* r) const {
      return c.Rows<T>(q, p, nullptr, nullptr, in, w, d, r);
    }
  };
  struct CamK {
    RefinedCorner c;
    template <typename T>
    bool operator()(const T* q, const T* p, const T* qk, const T* pk, const T* in, const T* d, T* r) const {
      return c.Rows<T>(q, p, qk, pk, in, nullptr, d, r);
    }
  };
  struct CamKWarped {
    RefinedCorner c;
    template <typename T>
    bool operator()(const T* q, const T* p, const T* qk, const T* pk, const T* in, const T* w, const T* d,
                    T* r) const {
      return c.Rows<T>(q, p, qk, pk, in, w, d, r);
    }
  };

  static ceres::CostFunction* Create(RefinedCorner c, bool camera_k, bool warped) {
    if (!camera_k && !warped) return new ceres::AutoDiffCostFunction<Cam0, 2, 4, 3, 9, 2>(new Cam0{std::move(c)});
    if (!camera_k)
      return new ceres::AutoDiffCostFunction<Cam0Warped, 2, 4, 3, 9, 2, 2>(new Cam0Warped{std::move(c)});
    if (!warped) return new ceres::AutoDiffCostFunction<CamK, 2, 4, 3, 4, 3, 9, 2>(new CamK{std::move(c)});
    return new ceres::AutoDiffCostFunction<CamKWarped, 2, 4, 3, 4, 3, 9, 2, 2>(new CamKWarped{std::move(c)});
  }
};

// The gauge of the refined points: with every point free, a shift, a turn in the plane and a change of scale of all
// of them are taken up by the board poses (and, for the scale, by every translation), so the data cannot tell them.
// These four rows hold them at the nominal target's: with x~_j, y~_j the nominal points about their mean and
// rho^2 the mean of x~^2 + y~^2,
//   r = [mean d_x, mean d_y, mean (x~ d_y - y~ d_x) / rho, mean (x~ d_x + y~ d_y) / rho] / sigma_gauge,
// the mean shift, turn (as a displacement at rho) and stretch (likewise) of the offsets, sigma_gauge = 1e-6 m.
// The refined target therefore has the nominal one's position, orientation and mean scale. Linear: analytic
// Jacobians. Parameter blocks: the offsets of the points in `points`' order (2 each, m). Residuals: 4.
class RefinedPointsGauge : public ceres::CostFunction {
 public:
  static constexpr double kSigma = 1e-6;  // m

  explicit RefinedPointsGauge(const std::vector<Eigen::Vector3d>& points) {
    const int n = static_cast<int>(points.size());
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : points) mean += p.head<2>();
    mean /= n;
    double rho2 = 0.0;
    for (const auto& p : points) rho2 += (p.head<2>() - mean).squaredNorm();
    rho2 /= n;
    const double rho = rho2 > 0 ? std::sqrt(rho2) : 1.0;
    rel_.resize(n);
    for (int j = 0; j < n; ++j) rel_[j] = (points[j].head<2>() - mean) / rho;
    w_ = 1.0 / (n * kSigma);
    set_num_residuals(4);
    for (int j = 0; j < n; ++j) mutable_parameter_block_sizes()->push_back(2);
  }

  bool Evaluate(double const* const* d, double* r, double** jac) const override {
    for (int k = 0; k < 4; ++k) r[k] = 0.0;
    for (size_t j = 0; j < rel_.size(); ++j) {
      const double x = rel_[j].x(), y = rel_[j].y();
      const double J[8] = {1, 0, 0, 1, -y, x, x, y};  // row-major 4 x 2
      for (int k = 0; k < 4; ++k) r[k] += w_ * (J[2 * k] * d[j][0] + J[2 * k + 1] * d[j][1]);
      if (jac && jac[j])
        for (int e = 0; e < 8; ++e) jac[j][e] = w_ * J[e];
    }
    return true;
  }

 private:
  std::vector<Eigen::Vector2d> rel_;
  double w_ = 1.0;
};

// hand_eye with the robot's station pose T_base_tool taken as exact (a constant of the residual):
//   T_cam_target = (T_base_tool T_tool_cam)^-1 T_base_target   (camera_from_target.h).
// Parameters: q_tool_cam, p_tool_cam, q_base_target, p_base_target, intrinsics. Residuals: 2 per corner.
// Eye-to-hand rigs (the camera fixed in the base, the target on the tool) are the same chain with the station
// inverted: T_cam_target = T_base_cam^-1 T_base_tool T_tool_target = (S X)^-1 Z with S = T_base_tool^-1,
// X = T_base_cam, Z = T_tool_target; the caller passes S as `T_base_tool` and X, Z in the two pose blocks.
struct StationResidual {
  StationResidual(TargetCorners corners, const Pose& T_base_tool)
      : corners_(std::move(corners)), T_base_tool_(T_base_tool) {}

  template <typename T>
  bool operator()(const T* q_tc, const T* p_tc, const T* q_bg, const T* p_bg, const T* intrinsics, T* r) const {
    return Evaluate(q_tc, p_tc, q_bg, p_bg, intrinsics, static_cast<const T*>(nullptr), r);
  }

  // The rows with the target bent by `warp` (null: flat).
  template <typename T>
  bool Evaluate(const T* q_tc, const T* p_tc, const T* q_bg, const T* p_bg, const T* intrinsics, const T* warp,
                T* r) const {
    Quat<T> q_ct;
    Vec3<T> p_ct;
    CameraFromTarget<T>(T_base_tool_.q.cast<T>(), T_base_tool_.p.cast<T>(), QuatFromArray(q_tc),
                        Vec3<T>(p_tc[0], p_tc[1], p_tc[2]), QuatFromArray(q_bg), Vec3<T>(p_bg[0], p_bg[1], p_bg[2]),
                        &q_ct, &p_ct);
    return corners_(q_ct, p_ct, intrinsics, r, warp);
  }

  static ceres::CostFunction* Create(LensModel lens,
                                     std::vector<Eigen::Vector3d> points,
                                     std::vector<Eigen::Vector2d> uv,
                                     const Pose& T_base_tool,
                                     double sigma_px,
                                     RobustLoss loss) {
    TargetCorners c = MakeTargetCorners(lens, std::move(points), std::move(uv), sigma_px, loss);
    const int m = c.rows();
    return new ceres::AutoDiffCostFunction<StationResidual, ceres::DYNAMIC, 4, 3, 4, 3, 9>(
        new StationResidual(std::move(c), T_base_tool), m);
  }

  TargetCorners corners_;
  Pose T_base_tool_;
};

// hand_eye on a warped board (BoardWarp): StationResidual with the warp's 2 entries (m) as a last block.
struct WarpedStationResidual {
  static ceres::CostFunction* Create(TargetCorners corners, const Pose& T_base_tool) {
    const int m = corners.rows();
    return WarpedCost<StationResidual, 4, 3, 4, 3, 9, 2>(StationResidual(std::move(corners), T_base_tool), m);
  }
};

// The robot's measurement of a station (DESIGN.md's robot pose residual at a station): the station's pose
// T_base_tool_i, a variable, against the controller's T_meas with noise sigma_rot (rad) and sigma_pos (m):
//   r_rot = Log(R_meas^T R_i) / sigma_rot,   r_pos = (p_i - p_meas) / sigma_pos   (6 rows, no robust loss).
// Parameters: q_base_tool_i (4), p_base_tool_i (3).
struct StationMeasurementResidual {
  StationMeasurementResidual(const Pose& T_base_tool_meas, double sigma_rot, double sigma_pos)
      : T_meas_(T_base_tool_meas), inv_sigma_rot_(1.0 / sigma_rot), inv_sigma_pos_(1.0 / sigma_pos) {}

  template <typename T>
  bool operator()(const T* q_bt, const T* p_bt, T* r) const {
    const Vec3<T> e_rot = LogQ(Quat<T>(T_meas_.q.conjugate().cast<T>() * QuatFromArray(q_bt)));
    for (int k = 0; k < 3; ++k) r[k] = e_rot[k] * T(inv_sigma_rot_);
    for (int k = 0; k < 3; ++k) r[3 + k] = (p_bt[k] - T(T_meas_.p[k])) * T(inv_sigma_pos_);
    return true;
  }

  static ceres::CostFunction* Create(const Pose& T_base_tool_meas, double sigma_rot, double sigma_pos) {
    return new ceres::AutoDiffCostFunction<StationMeasurementResidual, 6, 4, 3>(
        new StationMeasurementResidual(T_base_tool_meas, sigma_rot, sigma_pos));
  }

  Pose T_meas_;
  double inv_sigma_rot_, inv_sigma_pos_;
};

// hand_eye with the robot poses estimated (robot_poses: estimated): the station's pose T_base_tool_i is a
// variable measured by the controller (T_meas) with noise sigma_rot (rad) and sigma_pos (m). The corner rows as
// StationResidual with T_base_tool_i, then the robot pose residual (DESIGN.md):
//   r_rot = Log(R_meas^T R_i) / sigma_rot,   r_pos = (p_i - p_meas) / sigma_pos   (6 rows after the 2 m corner
// rows, no robust loss).
// Parameters: q_base_tool_i, p_base_tool_i, q_tool_cam, p_tool_cam, q_base_target, p_base_target, intrinsics.
// eye_to_hand: the variable is still the measured T_base_tool_i (so its noise stays the controller's), and the
// chain uses its inverse with the blocks X = T_base_cam, Z = T_tool_target (StationResidual above).
struct MeasuredStationResidual {
  MeasuredStationResidual(TargetCorners corners, const Pose& T_base_tool_meas, double sigma_rot, double sigma_pos,
                          bool eye_to_hand = false)
      : corners_(std::move(corners)), robot_(T_base_tool_meas, sigma_rot, sigma_pos), eye_to_hand_(eye_to_hand) {}

  template <typename T>
  bool operator()(const T* q_bt,
                  const T* p_bt,
                  const T* q_tc,
                  const T* p_tc,
                  const T* q_bg,
                  const T* p_bg,
                  const T* intrinsics,
                  T* r) const {
    return Evaluate(q_bt, p_bt, q_tc, p_tc, q_bg, p_bg, intrinsics, static_cast<const T*>(nullptr), r);
  }

  // The rows with the target bent by `warp` (null: flat).
  template <typename T>
  bool Evaluate(const T* q_bt, const T* p_bt, const T* q_tc, const T* p_tc, const T* q_bg, const T* p_bg,
                const T* intrinsics, const T* warp, T* r) const {
    Quat<T> q_s, q_ct;
    Vec3<T> p_s, p_ct;
    StationSide(q_bt, p_bt, eye_to_hand_, &q_s, &p_s);
    CameraFromTarget<T>(q_s, p_s, QuatFromArray(q_tc), Vec3<T>(p_tc[0], p_tc[1], p_tc[2]), QuatFromArray(q_bg),
                        Vec3<T>(p_bg[0], p_bg[1], p_bg[2]), &q_ct, &p_ct);
    if (!corners_(q_ct, p_ct, intrinsics, r, warp)) return false;
    return robot_(q_bt, p_bt, r + corners_.rows());
  }

  static ceres::CostFunction* Create(LensModel lens,
                                     std::vector<Eigen::Vector3d> points,
                                     std::vector<Eigen::Vector2d> uv,
                                     const Pose& T_base_tool_meas,
                                     double sigma_px,
                                     double sigma_rot,
                                     double sigma_pos,
                                     RobustLoss loss,
                                     bool eye_to_hand = false) {
    TargetCorners c = MakeTargetCorners(lens, std::move(points), std::move(uv), sigma_px, loss);
    const int m = c.rows() + 6;
    return new ceres::AutoDiffCostFunction<MeasuredStationResidual, ceres::DYNAMIC, 4, 3, 4, 3, 4, 3, 9>(
        new MeasuredStationResidual(std::move(c), T_base_tool_meas, sigma_rot, sigma_pos, eye_to_hand), m);
  }

  TargetCorners corners_;
  StationMeasurementResidual robot_;
  bool eye_to_hand_ = false;
};

// MeasuredStationResidual on a warped board (BoardWarp): the warp's 2 entries (m) as a last block.
struct WarpedMeasuredStationResidual {
  static ceres::CostFunction* Create(TargetCorners corners, const Pose& T_base_tool_meas, double sigma_rot,
                                     double sigma_pos, bool eye_to_hand = false) {
    const int m = corners.rows() + 6;
    return WarpedCost<MeasuredStationResidual, 4, 3, 4, 3, 4, 3, 9, 2>(
        MeasuredStationResidual(std::move(corners), T_base_tool_meas, sigma_rot, sigma_pos, eye_to_hand), m);
  }
};

// hand_eye with several cameras (the rig solve, solver/camera_rig.h): camera k's image at station i, with the
// chain of camera 0 and camera k's pose relative to camera 0,
//   T_cam0_target = (S_i X)^-1 Z   (StationResidual's chain: X = T_tool_cam0, Z = T_base_target, S_i = T_base_tool_i;
//                                   eye_to_hand X = T_base_cam0, Z = T_tool_target, S_i = T_base_tool_i^-1),
//   T_camk_target = T_cam0_camk^-1 T_cam0_target   (RigBoardPoseResidual's step),
// the corner rows only (a station's robot rows are StationMeasurementResidual, once per station whatever the
// cameras that see it). Parameter blocks, in this order, those the options name:
//   [q_base_tool_i (4), p_base_tool_i (3)]   when the station is a variable (robot_poses: estimated; otherwise S_i
//                                            is the constant `station`, already inverted for eye_to_hand),
//   q_X (4), p_X (3), q_Z (4), p_Z (3),
//   [q_cam0_camk (4), p_cam0_camk (3)]       for a camera k > 0,
//   camera k's intrinsics (9),
//   [warp (2), m]                            on a warped board (corners.extent).
// Residuals: 2 per corner. Dynamic autodiff: one functor for the eight layouts (a station problem is small).
struct RigStationResidual {
  struct Layout {
    bool station_variable = false;
    bool eye_to_hand = false;
    bool camera_pose = false;  // camera k > 0
    bool warped = false;
  };

  RigStationResidual(TargetCorners corners, const Pose& station, Layout layout)
      : corners_(std::move(corners)), station_(station), layout_(layout) {}

  template <typename T>
  bool operator()(T const* const* b, T* r) const {
    int i = 0;
    Quat<T> q_s = station_.q.cast<T>();
    Vec3<T> p_s = station_.p.cast<T>();
    if (layout_.station_variable) {
      StationSide(b[0], b[1], layout_.eye_to_hand, &q_s, &p_s);
      i = 2;
    }
    Quat<T> q_ct;
    Vec3<T> p_ct;
    CameraFromTarget<T>(q_s, p_s, QuatFromArray(b[i]), Vec3<T>(b[i + 1][0], b[i + 1][1], b[i + 1][2]),
                        QuatFromArray(b[i + 2]), Vec3<T>(b[i + 3][0], b[i + 3][1], b[i + 3][2]), &q_ct, &p_ct);
    i += 4;
    if (layout_.camera_pose) {
      CameraKFromCamera0(b[i], b[i + 1], &q_ct, &p_ct);
      i += 2;
    }
    const T* intrinsics = b[i++];
    return corners_(q_ct, p_ct, intrinsics, r, layout_.warped ? b[i] : static_cast<const T*>(nullptr));
  }

  // Those of the ten blocks q_base_tool, p_base_tool, q_X, p_X, q_Z, p_Z, q_cam0_camk, p_cam0_camk, intrinsics,
  // warp (or their sizes) that `layout` has, in the residual's order: the one list of the layouts' blocks, for
  // Create and for the caller's parameter pointers.
  template <class B>
  static std::vector<B> InLayout(const Layout& layout, const std::array<B, 10>& all) {
    const bool used[10] = {layout.station_variable, layout.station_variable, true, true, true, true,
                           layout.camera_pose,      layout.camera_pose,      true, layout.warped};
    std::vector<B> out;
    for (int k = 0; k < 10; ++k)
      if (used[k]) out.push_back(all[k]);
    return out;
  }

  // `station`: S_i when it is a constant (ignored with layout.station_variable).
  static ceres::CostFunction* Create(TargetCorners corners, const Pose& station, Layout layout) {
    const int m = corners.rows();
    auto* cf = new ceres::DynamicAutoDiffCostFunction<RigStationResidual, 4>(
        new RigStationResidual(std::move(corners), station, layout));
    for (int n : InLayout<int>(layout, {4, 3, 4, 3, 4, 3, 4, 3, 9, 2})) cf->AddParameterBlock(n);
    cf->SetNumResiduals(m);
    return cf;
  }

  TargetCorners corners_;
  Pose station_;
  Layout layout_;
};

}  // namespace rigcal
