// Reprojection residual of one image of camera k >= 1 of a rig with several cameras (problem.yaml more_cameras:) in
// the joint and camera_imu problems: camera k rides with camera 0,
//   T_X_camk = T_X_cam0 * T_cam0_camk      (X: tool, or base for eye_to_hand; slot 0 of calib_state.h),
// and has its own intrinsics and its own latency (camera k's stamp t_c: t = t_c - latency_k + offset (+ drift),
// clock.h with the clock block's offset and drift and camera k's latency in place of camera 0's).
// Everything else is ImageResidual's (image_residual.h): the same spline pose, target pose, projection, whitening
// and robust loss.
// Parameter blocks: q0..q3 (4), p0..p3 (3) spline knots; q_tool_cam (4), p_tool_cam (3) of camera 0; q_cam0_camk (4),
//   p_cam0_camk (3); q_base_target (4), p_base_target (3); camera k's intrinsics (9); clock (3: offset, drift, camera
//   0's latency, which this residual does not use); camera k's latency (1). 2N residuals.
// RigImageResidual is the reference (autodiff through everything); RigImageCost gives the same values and
// Jacobians faster: camera k's T_X_camk and clock by autodiff over the four pose blocks (14 variables), then
// ImageCost (split_costs.h) on the composed blocks, joined by the chain rule.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/jet.h>

#include <vector>

#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/split_costs.h"

namespace rigcal {

namespace rig_detail {

// T_X_camk = T_X_cam0 T_cam0_camk as (q (x y z w), p) from the four blocks.
template <typename T>
void ComposeCamera(const T* q_x0, const T* p_x0, const T* q_0k, const T* p_0k, T* q_xk, T* p_xk) {
  const Quat<T> qa = QuatFromArray(q_x0), qb = QuatFromArray(q_0k);
  const Quat<T> q = qa * qb;
  const Vec3<T> p = Vec3<T>(p_x0[0], p_x0[1], p_x0[2]) + qa * Vec3<T>(p_0k[0], p_0k[1], p_0k[2]);
  q_xk[0] = q.x();
  q_xk[1] = q.y();
  q_xk[2] = q.z();
  q_xk[3] = q.w();
  for (int i = 0; i < 3; ++i) p_xk[i] = p[i];
}

}  // namespace rig_detail

class RigImageResidual {
 public:
  explicit RigImageResidual(ImageResidual f) : f_(std::move(f)) {}
  int num_residuals() const { return f_.num_residuals(); }

  template <typename T>
  bool operator()(T const* const* x, T* residual) const {
    T q_xk[4], p_xk[3];
    rig_detail::ComposeCamera(x[8], x[9], x[10], x[11], q_xk, p_xk);
    const T clock_k[3] = {x[15][0], x[15][1], x[16][0]};
    return f_(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], q_xk, p_xk, x[12], x[13], x[14], clock_k, residual);
  }

  static ceres::CostFunction* Create(const ImageResidual& f) {
    auto* cf = new ceres::DynamicAutoDiffCostFunction<RigImageResidual, 4>(new RigImageResidual(f));
    for (int s : kBlockSizes) cf->AddParameterBlock(s);
    cf->SetNumResiduals(f.num_residuals());
    return cf;
  }
  static constexpr int kBlockSizes[17] = {4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3, 4, 3, kNumIntrinsics, 3, 1};

 private:
  ImageResidual f_;
};

class RigImageCost : public ceres::CostFunction {
 public:
  explicit RigImageCost(const ImageResidual& f) : inner_(f) {
    set_num_residuals(f.num_residuals());
    for (int s : RigImageResidual::kBlockSizes) mutable_parameter_block_sizes()->push_back(s);
  }

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const int m = num_residuals();
    const double clock_k[3] = {x[15][0], x[15][1], x[16][0]};
    if (!jacobians) {
      double q_xk[4], p_xk[3];
      rig_detail::ComposeCamera(x[8], x[9], x[10], x[11], q_xk, p_xk);
      const double* xi[14] = {x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], q_xk, p_xk, x[12], x[13], x[14], clock_k};
      return inner_.Evaluate(xi, residuals, nullptr);
    }
    // The composed pose and its derivatives over [q_x0 (0..3), p_x0 (4..6), q_0k (7..10), p_0k (11..13)].
    using J = ceres::Jet<double, 14>;
    J v[14];
    static const int kSizes[4] = {4, 3, 4, 3};
    for (int b = 0, k = 0; b < 4; ++b)
      for (int i = 0; i < kSizes[b]; ++i, ++k) v[k] = J(x[8 + b][i], k);
    J qj[4], pj[3];
    rig_detail::ComposeCamera(v, v + 4, v + 7, v + 11, qj, pj);
    const J comp[7] = {qj[0], qj[1], qj[2], qj[3], pj[0], pj[1], pj[2]};
    double q_xk[4], p_xk[3];
    for (int i = 0; i < 4; ++i) q_xk[i] = comp[i].a;
    for (int i = 0; i < 3; ++i) p_xk[i] = comp[4 + i].a;
    const double* xi[14] = {x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], q_xk, p_xk, x[12], x[13], x[14], clock_k};
    // The inner Jacobians: the knots and the intrinsics straight into ours, the composed pose and the clock here.
    std::vector<double> jq(static_cast<size_t>(m) * 4), jp(static_cast<size_t>(m) * 3), jc(static_cast<size_t>(m) * 3);
    double* ji[14];
    for (int b = 0; b < 8; ++b) ji[b] = jacobians[b];
    ji[8] = jq.data();
    ji[9] = jp.data();
    ji[10] = jacobians[12];
    ji[11] = jacobians[13];
    ji[12] = jacobians[14];
    ji[13] = jc.data();
    if (!inner_.Evaluate(xi, residuals, ji)) return false;
    // d r / d block b = J_q dq/db + J_p dp/db over the composition's 14 variables.
    for (int b = 0, off = 0; b < 4; off += kSizes[b], ++b) {
      double* out = jacobians[8 + b];
      if (!out) continue;
      for (int i = 0; i < m; ++i)
        for (int c = 0; c < kSizes[b]; ++c) {
          double g = 0;
          for (int k = 0; k < 4; ++k) g += jq[i * 4 + k] * comp[k].v[off + c];
          for (int k = 0; k < 3; ++k) g += jp[i * 3 + k] * comp[4 + k].v[off + c];
          out[i * kSizes[b] + c] = g;
        }
    }
    if (jacobians[15])
      for (int i = 0; i < m; ++i) {
        jacobians[15][i * 3 + 0] = jc[i * 3 + 0];
        jacobians[15][i * 3 + 1] = jc[i * 3 + 1];
        jacobians[15][i * 3 + 2] = 0.0;  // camera 0's latency: not camera k's
      }
    if (jacobians[16])
      for (int i = 0; i < m; ++i) jacobians[16][i] = jc[i * 3 + 2];
    return true;
  }
  ImageResidual& residual() { return inner_.residual(); }

 private:
  ImageCost inner_;
};

}  // namespace rigcal
