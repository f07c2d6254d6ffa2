#include "rigcal/problem/result_builder.h"

#include <cstdio>

#include <algorithm>
#include <cmath>

namespace rigcal {

void ResidualStats::Add(
    const std::string& key, const char* unit, double e2, int components, double sigma, const RobustLoss* loss) {
  Acc& a = acc_[key];
  a.unit = unit;
  a.ss += e2;
  a.ssw += e2 / (sigma * sigma);
  a.comps += components;
  a.n += 1;
  a.mx = std::max(a.mx, std::sqrt(e2));
  if (loss && loss->IsOutlier(e2 / (sigma * sigma))) ++a.outl;
}

std::map<std::string, SensorResiduals> ResidualStats::Finish() const {
  std::map<std::string, SensorResiduals> out;
  for (const auto& [key, a] : acc_) {
    if (a.n == 0) continue;
    SensorResiduals r;
    r.count = a.n;
    r.rms = std::sqrt(a.ss / a.comps);
    r.max = a.mx;
    r.outliers = a.outl;
    r.unit = a.unit;
    r.normalized_rms = std::sqrt(a.ssw / a.comps);
    out[key] = r;
  }
  return out;
}

double VarianceFactor(double chi2, long rows, long parameters) {
  const long dof = rows - parameters;
  return dof > 0 ? chi2 / dof : 0.0;
}

void FillEstimates(const Marginal& m, const HoldSet* holds, const DerivedTerms& derived, Result* r, double cov_scale) {
  std::map<std::string, int> tidx;
  for (size_t k = 0; k < m.tangent_names.size(); ++k) tidx[m.tangent_names[k]] = static_cast<int>(k);
  const int nt = static_cast<int>(m.tangent_names.size());
  // G maps tangent coordinates to the named scalars.
  std::vector<std::string> names;
  std::vector<Eigen::VectorXd> rows;
  for (auto& e : r->estimates) {
    if (holds && holds->Fixes(e.name)) {
      e.status = "held";
      continue;
    }
    Eigen::VectorXd g = Eigen::VectorXd::Zero(nt);
    bool has = false, observable = true;
    std::vector<std::pair<std::string, double>> terms;
    if (derived) terms = derived(e.name);
    if (terms.empty()) terms = {{e.name, 1.0}};
    for (const auto& [tn, w] : terms) {
      const auto it = tidx.find(tn);
      if (it == tidx.end()) continue;
      g[it->second] = w;
      has = true;
      observable = observable && m.observable[it->second];
    }
    if (!has) {
      e.status = "fixed";
      continue;
    }
    if (!observable) {
      e.status = "unobservable";
      continue;
    }
    e.status = "estimated";
    names.push_back(e.name);
    rows.push_back(g);
  }
  Eigen::MatrixXd G(rows.size(), nt);
  for (size_t i = 0; i < rows.size(); ++i) G.row(i) = rows[i].transpose();
  r->covariance = G * m.cov * G.transpose();
  if (cov_scale != 1.0) r->covariance *= cov_scale;
  r->covariance_names = names;
  for (size_t i = 0; i < names.size(); ++i) {
    for (auto& e : r->estimates)
      if (e.name == names[i]) e.sigma = std::sqrt(std::max(0.0, r->covariance(i, i)));
  }
}

std::string TargetPoseResidualRow(int64_t stamp_ns, const Eigen::Matrix<double, 6, 1>& r) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "%lld,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e\n", static_cast<long long>(stamp_ns), r[0], r[1],
                r[2], r[3], r[4], r[5]);
  return buf;
}

YAML::Node PoseNode(const Pose& T) {
  YAML::Node n;
  const Eigen::Vector3d rv = T.RotVec();
  for (int i = 0; i < 3; ++i) n[std::string("t") + "xyz"[i]] = T.p[i];
  for (int i = 0; i < 3; ++i) n[std::string("r") + "xyz"[i]] = rv[i];
  return n;
}

}  // namespace rigcal
