#include "rigcal/problem/outliers.h"

#include <algorithm>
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
  def.per_image = m->GetEnum("scale", {"image", "all"}, def.per_image ? "image" : "all") == "image";
  return def;
}

double RobustSigma2d(const std::vector<double>& norms) {
  if (norms.empty()) return 0.0;
  return Median(norms) / std::sqrt(2.0 * std::log(2.0));
}

double ImageOutlierScale(const OutlierOptions& o, double sigma_all, const std::vector<double>& image_norms) {
  if (!o.per_image || image_norms.size() < static_cast<size_t>(kMinCornersForImageScale)) return sigma_all;
  const double own = RobustSigma2d(image_norms);
  return std::min(std::max(sigma_all, own), kMaxImageScale * sigma_all);
}

YAML::Node OutlierNode(const OutlierLog& log) {
  YAML::Node n;
  n["reject"] = log.options.enabled;
  n["threshold_sigmas"] = log.options.threshold_sigmas;
  n["scale"] = log.options.per_image ? "image" : "all";
  n["rule"] =
      log.options.per_image
          ? "|u_pred - u_meas| > threshold_sigmas * sigma_i, sigma_i = min(max(sigma_robust, sigma_robust of the "
            "image), 4 sigma_robust) for an image of >= 8 corners (else sigma_robust), sigma_robust = median(|e|) / "
            "sqrt(2 ln 2) of all corners (px per coordinate); every corner classified again after each solve, until "
            "the set no longer changes"
          : "|u_pred - u_meas| > threshold_sigmas * sigma_robust, sigma_robust = median(|e|) / sqrt(2 ln 2) "
            "(px per coordinate); every corner classified again after each solve, until the set no longer changes";
  n["rounds"] = log.rounds;
  YAML::Node sr(YAML::NodeType::Sequence);
  for (double s : log.sigma_robust) sr.push_back(s);
  sr.SetStyle(YAML::EmitterStyle::Flow);
  n["sigma_robust_px"] = sr;
  if (log.options.per_image) {
    YAML::Node own(YAML::NodeType::Sequence);
    for (long k : log.images_own_scale) own.push_back(k);
    own.SetStyle(YAML::EmitterStyle::Flow);
    n["images_with_own_scale"] = own;  // per round: images judged against their own (larger) scale
  }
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
