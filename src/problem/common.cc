#include "rigcal/problem/common.h"

#include <algorithm>

#include "rigcal/core/yaml_reader.h"

namespace rigcal {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

void SetPose(const Pose& T, double* q, double* p) {
  q[0] = T.q.x();
  q[1] = T.q.y();
  q[2] = T.q.z();
  q[3] = T.q.w();
  for (int i = 0; i < 3; ++i) p[i] = T.p[i];
}

Pose GetPose(const double* q, const double* p) { return Pose(QuatFromArray(q), Eigen::Vector3d(p[0], p[1], p[2])); }

RobustLoss ReadLoss(const YamlMap& parent, const std::string& key, RobustLoss def) {
  if (!parent.Has(key)) {
    parent.Ignore(key);
    return def;
  }
  const YamlMap m = parent.GetMap(key);
  const std::string type = m.GetEnum("type", {"none", "huber", "cauchy"}, LossName(def.type));
  RobustLoss l;
  l.type = type == "huber" ? LossType::kHuber : type == "cauchy" ? LossType::kCauchy : LossType::kNone;
  l.scale = m.GetDouble("scale", def.scale);
  if (!(l.scale > 0)) m.Fail("scale", "must be > 0 (in sigmas)");
  return l;
}

}  // namespace rigcal
