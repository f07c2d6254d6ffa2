#include "rigcal/problem/outliers.h"

#include <cmath>

#include <yaml-cpp/yaml.h>

#include "rigcal/core/yaml_reader.h"
#include "rigcal/problem/common.h"

namespace rigcal {

OutlierOptions ReadOutlierOptions(const YamlMap& root, OutlierOptions def) {
  auto m = root.GetOptionalMap("outliers");
  if (!m) return def;
  def.enabled = m->GetBool("reject", def.enabled);
  def.threshold_sigmas = m->GetDouble("threshold_sigmas", def.threshold_sigmas);
  if (!(def.threshold_sigmas > 1.0) || !std::isfinite(def.threshold_sigmas))
    m->Fail("threshold_sigmas", "must be a number > 1 (robust sigmas)");
  def.max_rounds = m->GetInt("max_rounds", def.max_rounds);
  if (def.max_rounds < 1) m->Fail("max_rounds", "must be >= 1");
  return def;
}

double RobustSigma2d(const std::vector<double>& norms) {
  if (norms.empty()) return 0.0;
  return Median(norms) / std::sqrt(2.0 * std::log(2.0));
}

YAML::Node OutlierNode(const OutlierLog& log) {
  YAML::Node n;
  n["reject"] = log.options.enabled;
  n["threshold_sigmas"] = log.options.threshold_sigmas;
  n["rule"] = "|u_pred - u_meas| > threshold_sigmas * sigma_robust, sigma_robust = median(|e|) / sqrt(2 ln 2) "
              "(px per coordinate); every corner classified again after each solve, until the set no longer changes";
  n["rounds"] = log.rounds;
  YAML::Node sr(YAML::NodeType::Sequence);
  for (double s : log.sigma_robust) sr.push_back(s);
  sr.SetStyle(YAML::EmitterStyle::Flow);
  n["sigma_robust_px"] = sr;
  n["measurements"] = log.measurements;
  std::vector<RejectedCorner> all = log.rejected;
  all.insert(all.end(), log.dropped_rejected.begin(), log.dropped_rejected.end());
  n["rejected_count"] = static_cast<long>(all.size());
  n["rejected_fraction"] =
      log.measurements > 0 ? static_cast<double>(all.size()) / static_cast<double>(log.measurements) : 0.0;
  YAML::Node rows(YAML::NodeType::Sequence);
  for (const RejectedCorner& r : all) {
    YAML::Node e(YAML::NodeType::Sequence);
    e.push_back(r.stamp_ns);
    e.push_back(r.id);
    e.push_back(r.du);
    e.push_back(r.dv);
    e.push_back(r.round);
    e.SetStyle(YAML::EmitterStyle::Flow);
    rows.push_back(e);
  }
  n["rejected_columns"] = "[stamp_ns, corner_id, du_px, dv_px, round]  (du, dv = u_pred - u_meas)";
  n["rejected"] = rows;
  YAML::Node dropped(YAML::NodeType::Sequence);
  for (int64_t s : log.images_dropped) dropped.push_back(s);
  dropped.SetStyle(YAML::EmitterStyle::Flow);
  n["images_dropped_stamp_ns"] = dropped;
  return n;
}

}  // namespace rigcal
