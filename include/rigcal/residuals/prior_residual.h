// Gaussian priors on parameter blocks (configuration: e.g. the target pose
// from the two calibration marks at 1 cm, the lever arm from a ruler).
//
// VectorPrior:   r_k = (x_k - mean_k) / sigma_k             (any size n)
// RotationPrior: r = Log(q * q_mean^-1) / sigma (per axis)  (left perturbation, full angle)
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>

#include <Eigen/Core>

#include "rigcal/core/lie.h"

namespace rigcal {

class VectorPrior : public ceres::CostFunction {
 public:
  VectorPrior(const Eigen::VectorXd& mean, const Eigen::VectorXd& sigma) : mean_(mean), inv_sigma_(sigma.cwiseInverse()) {
    set_num_residuals(static_cast<int>(mean.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(mean.size()));
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const int n = static_cast<int>(mean_.size());
    for (int i = 0; i < n; ++i) residuals[i] = (x[0][i] - mean_[i]) * inv_sigma_[i];
    if (jacobians && jacobians[0]) {
      for (int i = 0; i < n * n; ++i) jacobians[0][i] = 0.0;
      for (int i = 0; i < n; ++i) jacobians[0][i * n + i] = inv_sigma_[i];
    }
    return true;
  }

 private:
  Eigen::VectorXd mean_, inv_sigma_;
};

class RotationPrior {
 public:
  RotationPrior(const Eigen::Quaterniond& mean, const Eigen::Vector3d& sigma)
      : mean_inv_(mean.conjugate()), inv_sigma_(sigma.cwiseInverse()) {}
  template <typename T>
  bool operator()(const T* q, T* r) const {
    const Vec3<T> d = LogQ(Quat<T>(QuatFromArray(q) * mean_inv_.cast<T>()));
    for (int i = 0; i < 3; ++i) r[i] = d[i] * T(inv_sigma_[i]);
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Quaterniond& mean, const Eigen::Vector3d& sigma) {
    return new ceres::AutoDiffCostFunction<RotationPrior, 3, 4>(new RotationPrior(mean, sigma));
  }

 private:
  Eigen::Quaterniond mean_inv_;
  Eigen::Vector3d inv_sigma_;
};

}  // namespace rigcal
