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
#include <utility>
#include <vector>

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

// Sigmas under errors correlated in time (the joint problem's time_correlation.parameters; README, Sigmas under
// errors correlated in time; the static problems use the sandwich of problem/time_correlation.h instead). C = H^-1 is the inverse information
// of the problem's whitened residuals, and the covariance reported is reported_scale C (a variance factor applied
// after the solve; 1 when the weights already carry the noise). G (parameters x bins) holds the reduced scores of
// the rows summed per bin of time (ComputeBinnedScores). With the Newey-West (Bartlett, `lags` bins) meat M of G,
// C M C is the long-run (sandwich) covariance, and per parameter
//   q_i = (C M C)_ii / (reported_scale C_ii)
// is 1 within null_se = sqrt(2 sum_l w_l^2 / bins) (NeweyWestNullSpread; bins: those with rows) when the errors are
// independent between rows, and larger when they persist over several rows. Every parameter with
// q_i > 1 + 3 null_se (0.1 % by chance) is widened to q_i C_ii along its own coordinate (WidenAlongInformation),
// largest q_i first; one that the earlier ones already widened enough is left as it is.
struct LongRunWidening {
  double null_se = 0;
  int bins = 0, lags = 0;
  Eigen::VectorXd q;                                    // per parameter (0 where C_ii is 0)
  Eigen::VectorXd model_var;                            // C's diagonal before
  std::vector<std::pair<Eigen::Index, double>> flagged;  // (parameter, sqrt(q_i)) beyond 1 + 3 null_se, largest first
};
LongRunWidening WidenByLongRunScores(Eigen::MatrixXd* C, const Eigen::MatrixXd& G, const std::vector<long>& rows,
                                     int lags, double reported_scale = 1.0);

}  // namespace rigcal
