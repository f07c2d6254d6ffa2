// Small helpers every problem shares (one copy each).
#pragma once

#include <string>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

class YamlMap;

// The element at size/2 after partial sorting (the upper median of an even count); 0 for an empty list.
double Median(std::vector<double> v);

// A pose into / from a block pair q (x y z w, Eigen's order) and p (3).
void SetPose(const Pose& T, double* q, double* p);
Pose GetPose(const double* q, const double* p);

// A robust loss from the map `key` of `parent` ({type: none | huber | cauchy, scale: > 0 in sigmas}); `def` when
// the key is absent; InputError naming the file, line and key otherwise.
RobustLoss ReadLoss(const YamlMap& parent, const std::string& key, RobustLoss def);

}  // namespace rigcal
