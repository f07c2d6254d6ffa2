#include "rigcal/problem/blocks.h"

#include <algorithm>

namespace rigcal {

bool ParamBlock::IsFixed(int entry) const { return std::find(fixed.begin(), fixed.end(), entry) != fixed.end(); }

std::vector<int> ParamBlock::FreeEntries() const {
  std::vector<int> out;
  for (int i = 0; i < tangent_size(); ++i)
    if (!IsFixed(i)) out.push_back(i);
  return out;
}

ParamBlock& BlockTable::Add(const std::string& name,
                            double* data,
                            int ambient,
                            ManifoldKind manifold,
                            BlockRole role,
                            std::vector<std::string> tangent_names,
                            const BlockChoice* choice) {
  ParamBlock b;
  b.name = name;
  b.data = data;
  b.ambient = ambient;
  b.manifold = manifold;
  b.role = role;
  b.choice = choice;
  b.tangent_names = std::move(tangent_names);
  b.used = role == BlockRole::kNuisance;
  if (choice && choice->mode == BlockMode::kFixed)
    for (int i = 0; i < b.tangent_size(); ++i) b.fixed.push_back(i);
  index_[data] = blocks_.size();
  blocks_.push_back(std::move(b));
  return blocks_.back();
}

void BlockTable::Fix(ParamBlock* b, int entry) {
  if (b->IsFixed(entry)) return;
  b->fixed.push_back(entry);
  std::sort(b->fixed.begin(), b->fixed.end());
}

void BlockTable::ApplyHolds(const std::map<std::string, double>& holds) {
  for (auto& b : blocks_) {
    for (int i = 0; i < b.tangent_size() && i < static_cast<int>(b.tangent_names.size()); ++i) {
      const auto it = holds.find(b.tangent_names[i]);
      if (it == holds.end()) continue;
      if (it->second == 0.0 && b.manifold == ManifoldKind::kVector)
        b.fixed.push_back(i);
      else
        b.held_sigma.push_back({i, it->second == 0.0 ? 1e-9 : it->second});
    }
    std::sort(b.fixed.begin(), b.fixed.end());
    b.fixed.erase(std::unique(b.fixed.begin(), b.fixed.end()), b.fixed.end());
  }
}

ParamBlock* BlockTable::Find(const double* data) {
  const auto it = index_.find(data);
  return it == index_.end() ? nullptr : &blocks_[it->second];
}

const ParamBlock* BlockTable::Find(const double* data) const {
  const auto it = index_.find(data);
  return it == index_.end() ? nullptr : &blocks_[it->second];
}

const ParamBlock* BlockTable::Find(const std::string& name) const {
  for (const auto& b : blocks_)
    if (b.name == name) return &b;
  return nullptr;
}

void BlockTable::MarkUsed(const double* data) {
  if (ParamBlock* b = Find(data)) b->used = true;
}

void BlockTable::Finalize(ceres::Problem* problem) {
  n_calibration_ = n_nuisance_ = 0;
  for (auto& b : blocks_) {
    if (!b.used) continue;
    const int full = b.tangent_size();
    const bool calibration = b.role == BlockRole::kCalibration;
    if (static_cast<int>(b.fixed.size()) >= full) {
      problem->SetParameterBlockConstant(b.data);
      b.free = 0;
      continue;
    }
    if (calibration && b.manifold == ManifoldKind::kQuaternion) {
      problem->SetManifold(b.data, &quat_);
    } else if (!b.fixed.empty()) {
      subsets_.push_back(std::make_unique<ceres::SubsetManifold>(b.ambient, b.fixed));
      problem->SetManifold(b.data, subsets_.back().get());
    }
    b.free = full - static_cast<int>(b.fixed.size());
    int& n = calibration ? n_calibration_ : n_nuisance_;
    b.offset = n;
    n += b.free;
    if (!b.tangent_names.empty()) {
      std::vector<std::string> names;
      for (int i : b.FreeEntries()) names.push_back(b.tangent_names[i]);
      b.tangent_names = names;
    }
  }
}

std::vector<std::string> BlockTable::CalibrationNames() const {
  std::vector<std::string> names;
  for (const auto& b : blocks_)
    if (b.role == BlockRole::kCalibration && b.used && b.offset >= 0)
      for (const auto& n : b.tangent_names) names.push_back(n);
  return names;
}

}  // namespace rigcal
