#include "rigcal/problem/covariance_widening.h"

#include <algorithm>
#include <cmath>

#include "rigcal/problem/information.h"

namespace rigcal {

LongRunWidening WidenByLongRunScores(Eigen::MatrixXd* C, const Eigen::MatrixXd& G, const std::vector<long>& rows,
                                     int lags, double reported_scale) {
  LongRunWidening w;
  const Eigen::Index n = C->rows();
  w.model_var = C->diagonal();
  w.q = Eigen::VectorXd::Zero(n);
  if (G.rows() != n || G.cols() == 0) return w;
  for (long r : rows) w.bins += r > 0;
  w.lags = std::max(0, std::min(lags, static_cast<int>(G.cols()) - 1));
  w.null_se = NeweyWestNullSpread(w.lags, w.bins);
  const Eigen::MatrixXd M = NeweyWestMeat(G, w.lags);
  const Eigen::VectorXd lr = (*C * M * *C).diagonal();
  std::vector<Eigen::Index> flagged;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(w.model_var[i] > 0)) continue;
    w.q[i] = lr[i] / (reported_scale * w.model_var[i]);
    if (w.q[i] > 1.0 + 3.0 * w.null_se) flagged.push_back(i);
  }
  std::sort(flagged.begin(), flagged.end(), [&w](Eigen::Index a, Eigen::Index b) { return w.q[a] > w.q[b]; });
  for (const Eigen::Index i : flagged) {
    WidenAlongInformation(C, i, w.q[i] * w.model_var[i]);
    w.flagged.push_back({i, std::sqrt(w.q[i])});
  }
  return w;
}

}  // namespace rigcal
