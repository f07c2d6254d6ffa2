// The normal equations of a problem's records, the one accumulation under the information (information.h) and the
// solver of lm.h.
#pragma once

#include <Eigen/Core>
#include <map>
#include <vector>

#include "rigcal/problem/problem.h"

namespace rigcal {

// The normal equations at a problem's values: H = J^T J as H_cc (num_calibration^2, both triangles), H_cn
// (num_calibration x num_nuisance) and the lower band of H_nn (band[col * width + (row - col)], width =
// InformationOptions' band or block), and the gradient g = J^T r (gc, gn), r the whitened residuals (robust losses
// inside the functors); chi2 = r^T r. The one accumulation under the information and the solver of lm.h.
struct NormalEquations {
  Eigen::MatrixXd Hcc, Hcn;
  std::vector<double> band;
  Eigen::VectorXd gc, gn;
  double chi2 = 0;
  long m = 0;
  std::map<Family, double> chi2_by_family;
  std::map<Family, long> rows_by_family;
};

}  // namespace rigcal
