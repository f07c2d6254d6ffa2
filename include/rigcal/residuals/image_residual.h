// Reprojection residual of all target corners of one image (DESIGN.md).
//
// Time:       t = t_c - camera_latency + clock.offset (+ drift), see clock.h;
//             u = (t - t_seg) / dt with the segment chosen at construction.
// Pose:       T_cam_target(t) = (T_base_tool(t) * T_tool_cam)^-1 * T_base_target,
//             composed once per image; every corner is projected from it.
//             Eye-to-hand (invert_robot): the robot side is T_base_tool(t)^-1 and the two slots hold
//             T_base_cam and T_tool_target: T_cam_target = T_base_cam^-1 T_base_tool(t) T_tool_target.
// Prediction: u_j = Project(intrinsics, R_cam_target * X_j + p_cam_target)
// Error:      (u_j - u_meas_j) / sigma_px, then the robust loss per corner.
// Parameter blocks: q0..q3 (4), p0..p3 (3) spline knots; q_tool_cam (4),
//   p_tool_cam (3), q_base_target (4), p_base_target (3), intrinsics (9, layout
//   in models/camera.h), clock (3, layout in clock.h). 2N residuals.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <vector>

#include "rigcal/models/camera.h"
#include "rigcal/models/spline.h"
#include "rigcal/residuals/camera_from_target.h"
#include "rigcal/residuals/clock.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

class ImageResidual {
 public:
  ImageResidual(LensModel model, std::vector<Eigen::Vector3d> points, std::vector<Eigen::Vector2d> uv, double t_pc,
                double t_segment, double inv_dt, double sigma_px, RobustLoss loss, bool invert_robot = false)
      : model_(model),
        points_(std::move(points)),
        uv_(std::move(uv)),
        t_pc_(t_pc),
        t_segment_(t_segment),
        inv_dt_(inv_dt),
        w_(1.0 / sigma_px),
        loss_(loss),
        invert_robot_(invert_robot) {}

  int num_residuals() const { return 2 * static_cast<int>(points_.size()); }

  template <typename T>
  bool operator()(const T* q0, const T* q1, const T* q2, const T* q3, const T* p0, const T* p1, const T* p2,
                  const T* p3, const T* q_tool_cam, const T* p_tool_cam, const T* q_base_target,
                  const T* p_base_target, const T* intrinsics, const T* clock, T* residual) const {
    const T t = RobotTime(clock, t_pc_, true);
    const T u = (t - T(t_segment_)) * T(inv_dt_);
    const T* qs[4] = {q0, q1, q2, q3};
    const T* ps[4] = {p0, p1, p2, p3};
    SplineSample<T> s;
    EvaluateSplineSegment(qs, ps, u, inv_dt_, 0, &s);
    const T state[7] = {s.q.x(), s.q.y(), s.q.z(), s.q.w(), s.p.x(), s.p.y(), s.p.z()};
    return FromState(state, q_tool_cam, p_tool_cam, q_base_target, p_base_target, intrinsics, residual);
  }

  // The prediction from the spline pose [q (x y z w), p] (7) and the calibration.
  template <typename T>
  bool FromState(const T* state, const T* q_tool_cam, const T* p_tool_cam, const T* q_base_target,
                 const T* p_base_target, const T* intrinsics, T* residual) const {
    T q_ct[4], p_ct[3];
    CameraPose(state, q_tool_cam, p_tool_cam, q_base_target, p_base_target, q_ct, p_ct);
    return Corners(q_ct, p_ct, intrinsics, residual);
  }

  // T_cam_target (q (x y z w), p) of the image from the spline pose and the extrinsics (the split ImageCost's
  // per-image stage).
  template <typename T>
  void CameraPose(const T* state, const T* q_tool_cam, const T* p_tool_cam, const T* q_base_target,
                  const T* p_base_target, T* q_ct_out, T* p_ct_out) const {
    Quat<T> q_bt_tool(state[3], state[0], state[1], state[2]);
    Vec3<T> p_bt_tool(state[4], state[5], state[6]);
    if (invert_robot_) {  // S = T_base_tool^-1 = (R^T, -R^T p)
      q_bt_tool = q_bt_tool.conjugate();
      p_bt_tool = -(q_bt_tool * p_bt_tool);
    }
    // T_cam_target = (T_base_tool * T_tool_cam)^-1 * T_base_target (camera_from_target.h).
    Quat<T> q_ct;
    Vec3<T> p_ct;
    CameraFromTarget<T>(q_bt_tool, p_bt_tool, QuatFromArray(q_tool_cam), Vec3<T>(Eigen::Map<const Vec3<T>>(p_tool_cam)),
                        QuatFromArray(q_base_target), Vec3<T>(Eigen::Map<const Vec3<T>>(p_base_target)), &q_ct, &p_ct);
    q_ct_out[0] = q_ct.x();
    q_ct_out[1] = q_ct.y();
    q_ct_out[2] = q_ct.z();
    q_ct_out[3] = q_ct.w();
    for (int i = 0; i < 3; ++i) p_ct_out[i] = p_ct[i];
  }

  // The corners' whitened (robust) residuals from T_cam_target and the intrinsics (the split ImageCost's per-corner
  // stage).
  template <typename T>
  bool Corners(const T* q_ct, const T* p_ct_in, const T* intrinsics, T* residual) const {
    const Mat3<T> R_ct = QuatFromArray(q_ct).toRotationMatrix();
    const Vec3<T> p_ct(p_ct_in[0], p_ct_in[1], p_ct_in[2]);
    for (size_t j = 0; j < points_.size(); ++j) {
      const Vec3<T> X = R_ct * points_[j].cast<T>() + p_ct;
      T uv[2];
      if (!Project(model_, intrinsics, X, uv)) return false;
      T* r = residual + 2 * j;
      r[0] = (uv[0] - T(uv_[j].x())) * T(w_);
      r[1] = (uv[1] - T(uv_[j].y())) * T(w_);
      loss_.Apply(r, 2);
    }
    return true;
  }

  // Robot time of the image and its derivative with respect to the clock block.
  double Time(const double* clock, double* dt_dclock) const {
    const double t_true = t_pc_ - clock[2];
    dt_dclock[0] = 1.0;
    dt_dclock[1] = t_true;
    dt_dclock[2] = -(1.0 + clock[1]);
    return RobotTime(clock, t_pc_, true);
  }
  double t_segment() const { return t_segment_; }
  double inv_dt() const { return inv_dt_; }
  // The model and measurements, for ImageCost's closed-form per-corner stage.
  LensModel model() const { return model_; }
  const Eigen::Vector3d& point(int j) const { return points_[j]; }
  const Eigen::Vector2d& measured(int j) const { return uv_[j]; }
  double weight() const { return w_; }
  // The whitening set again (a re-solve with re-estimated noise keeps its residuals: JointProblem::Renoise).
  void SetSigma(double sigma_px) { w_ = 1.0 / sigma_px; }
  const RobustLoss& loss() const { return loss_; }

  static ceres::CostFunction* Create(ImageResidual* functor) {
    auto* cf = new ceres::AutoDiffCostFunction<ImageResidual, ceres::DYNAMIC, 4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3,
                                               kNumIntrinsics, 3>(functor, functor->num_residuals());
    return cf;
  }

 private:
  LensModel model_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<Eigen::Vector2d> uv_;
  double t_pc_, t_segment_, inv_dt_, w_;
  RobustLoss loss_;
  bool invert_robot_ = false;
};

}  // namespace rigcal
