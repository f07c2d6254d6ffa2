// Widening one parameter's sigma in a joint covariance without making any combination of parameters more certain.
//
// Scaling the parameter's row and column of C (C <- D C D, D = diag(1, .., f, .., 1)) gives it the wanted variance
// but bends every correlation it has: for a combination a that the data pin down (a^T C a small because the
// parameter and its partners cancel, e.g. the principal point against the camera's rotation), a^T D C D a is no
// longer small nor equal to a^T C a, and an estimate that is right along a is then judged many sigmas off (the Monte
// Carlo NEES of the tiny experiment: 140.8 against 56.9 without the widening, seed 70).
//
// The widening here removes information along the parameter's own coordinate only, H' = H - alpha e_i e_i^T
// (0 < alpha < 1 / C_ii), which by Sherman-Morrison is
//   C' = C + beta u u^T,   u = C e_i (the column i of C),   beta = (target - C_ii) / C_ii^2,
// so that C'_ii = target. C' - C is positive semidefinite: no direction's variance shrinks, and a direction a with
// a^T C a small has a^T u = (C a)_i small too, so it stays as certain as the data make it. The other parameters
// widen by their regression on parameter i (corr_ij^2 (target - C_ii) / C_ii of their variance).
#pragma once

#include <Eigen/Core>

namespace rigcal {

// Raises C(i, i) to `target` by C += beta C e_i e_i^T C (above). A target at or below C(i, i), or a C(i, i) that is
// not positive, leaves C as it is. Returns whether C changed.
inline bool WidenAlongInformation(Eigen::MatrixXd* C, Eigen::Index i, double target) {
  const double v = (*C)(i, i);
  if (!(v > 0.0) || !(target > v)) return false;
  const Eigen::VectorXd u = C->col(i);
  *C += ((target - v) / (v * v)) * (u * u.transpose());
  return true;
}

}  // namespace rigcal
