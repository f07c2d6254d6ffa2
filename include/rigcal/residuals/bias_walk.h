// The IMU biases as random walks (solver/calib_state.h BiasWalk): the prior between neighbouring knots and the IMU
// residual with its biases interpolated between two knots.
//
// BiasWalkPrior:  r = (b_k+1 - b_k) / (density sqrt(dt))      (3 rows; blocks b_k (3), b_k+1 (3))
//   The increments of a Wiener process of that density over dt are independent N(0, density^2 dt), so the prior
//   is exact for the knot values.
// WalkImuCost:    the residual of an inner IMU cost (ImuCost or the autodiff ImuResidual, 18 blocks, gyro bias
//   block 13, accelerometer bias block 15) with
//     b_g = (1 - lg) b_g,k + lg b_g,k+1,   b_a = (1 - la) b_a,k + la b_a,k+1,
//   blocks: the inner's 18 with 13 = b_g,k and 15 = b_a,k, then b_g,k+1 (when the gyro walks), then b_a,k+1
//   (when the accelerometer walks). The residual is linear in the bias, so
//     dr/db_k = (1 - l) dr/db,   dr/db_k+1 = l dr/db.
#pragma once

#include <ceres/cost_function.h>

#include <cmath>
#include <memory>
#include <vector>

namespace rigcal {

class BiasWalkPrior : public ceres::CostFunction {
 public:
  BiasWalkPrior(double density, double dt) : inv_sigma_(1.0 / (density * std::sqrt(dt))) {
    set_num_residuals(3);
    mutable_parameter_block_sizes()->push_back(3);
    mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    for (int i = 0; i < 3; ++i) r[i] = (x[1][i] - x[0][i]) * inv_sigma_;
    for (int b = 0; b < 2; ++b) {
      if (!jac || !jac[b]) continue;
      for (int i = 0; i < 9; ++i) jac[b][i] = 0.0;
      for (int i = 0; i < 3; ++i) jac[b][4 * i] = b == 0 ? -inv_sigma_ : inv_sigma_;
    }
    return true;
  }

  // The walk's density set again (JointProblem::Renoise).
  void SetDensity(double density, double dt) { inv_sigma_ = 1.0 / (density * std::sqrt(dt)); }

 private:
  double inv_sigma_;
};

class WalkImuCost : public ceres::CostFunction {
 public:
  static constexpr int kGyroBias = 13, kAccelBias = 15, kInnerBlocks = 18;
  // lambda_* < 0: that sensor's bias is constant (no second knot block).
  WalkImuCost(ceres::CostFunction* inner, double lambda_gyro, double lambda_accel)
      : inner_(inner), lg_(lambda_gyro), la_(lambda_accel) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
    if (lg_ >= 0) mutable_parameter_block_sizes()->push_back(3);
    if (la_ >= 0) mutable_parameter_block_sizes()->push_back(3);
  }
  int gyro_next() const { return lg_ >= 0 ? kInnerBlocks : -1; }
  int accel_next() const { return la_ >= 0 ? kInnerBlocks + (lg_ >= 0 ? 1 : 0) : -1; }

  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    const int m = num_residuals();
    double bg[3], ba[3];
    std::vector<const double*> p(x, x + kInnerBlocks);
    Interpolate(x, kGyroBias, gyro_next(), lg_, bg, &p);
    Interpolate(x, kAccelBias, accel_next(), la_, ba, &p);
    if (!jac) return inner_->Evaluate(p.data(), r, nullptr);
    // A walking bias's Jacobian goes to a scratch block and is split between its two knots; a constant one is the
    // inner cost's own.
    std::vector<double*> j(jac, jac + kInnerBlocks);
    std::vector<double> jg(3 * m), ja(3 * m);
    const bool split_g = Routes(jac, kGyroBias, gyro_next(), jg.data(), &j);
    const bool split_a = Routes(jac, kAccelBias, accel_next(), ja.data(), &j);
    if (!inner_->Evaluate(p.data(), r, j.data())) return false;
    if (split_g) Scatter(jg, m, lg_, jac[kGyroBias], jac[gyro_next()]);
    if (split_a) Scatter(ja, m, la_, jac[kAccelBias], jac[accel_next()]);
    return true;
  }

 private:
  static void Interpolate(double const* const* x, int k, int next, double l, double* out,
                          std::vector<const double*>* p) {
    if (next < 0) return;
    for (int i = 0; i < 3; ++i) out[i] = (1 - l) * x[k][i] + l * x[next][i];
    (*p)[k] = out;
  }
  // For a walking bias (next >= 0) whose knots' Jacobians are wanted: the inner Jacobian to `scratch`, true.
  static bool Routes(double** jac, int k, int next, double* scratch, std::vector<double*>* inner) {
    if (next < 0 || (!jac[k] && !jac[next])) return false;
    (*inner)[k] = scratch;
    return true;
  }
  static void Scatter(const std::vector<double>& jb, int m, double l, double* jk, double* jnext) {
    for (int i = 0; i < 3 * m; ++i) {
      if (jk) jk[i] = (1 - l) * jb[i];
      if (jnext) jnext[i] = l * jb[i];
    }
  }

  std::unique_ptr<ceres::CostFunction> inner_;
  double lg_, la_;
};

}  // namespace rigcal
