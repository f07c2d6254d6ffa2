#include "rigcal/problem/problem.h"

#include "rigcal/core/error.h"
#include "rigcal/residuals/prior_residual.h"

namespace rigcal {

const char* FamilyName(Family f) {
  switch (f) {
    case Family::kCorners:
      return "corners";
    case Family::kImu:
      return "imu";
    case Family::kRobotPose:
      return "robot_pose";
    case Family::kTargetPose:
      return "target_pose";
    case Family::kPrior:
      return "prior";
    case Family::kGyroWalk:
      return "gyro_bias_walk";
    case Family::kAccelWalk:
      return "accel_bias_walk";
  }
  return "?";
}

Problem::Problem() {
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(po);
}

ParamBlock& Problem::AddNuisance(const std::string& name, double* data, int ambient, ManifoldKind manifold) {
  ParamBlock& b = table_.Add(name, data, ambient, manifold, BlockRole::kNuisance);
  if (manifold == ManifoldKind::kQuaternion)
    problem_->AddParameterBlock(data, ambient, table_.quaternion_manifold());
  else
    problem_->AddParameterBlock(data, ambient);
  return b;
}

ParamBlock& Problem::AddCalibration(const std::string& name,
                                    double* data,
                                    int ambient,
                                    ManifoldKind manifold,
                                    std::vector<std::string> tangent_names,
                                    const BlockChoice* choice) {
  return table_.Add(name, data, ambient, manifold, BlockRole::kCalibration, std::move(tangent_names), choice);
}

void Problem::AddResidual(ceres::CostFunction* cost, const std::vector<double*>& params, Family family, int index,
                          int segment, int camera) {
  problem_->AddResidualBlock(cost, nullptr, params);
  records_.push_back({cost, params, family, index, segment, camera});
  for (double* p : params) table_.MarkUsed(p);
}

void Problem::AddSelectionPriors(const std::string& file) {
  for (auto& b : table_.blocks()) {
    if (!b.used || !b.choice || b.choice->mode != BlockMode::kPrior) continue;
    const Eigen::VectorXd sigma = *b.choice->prior_sigma;
    const std::optional<Eigen::VectorXd> mean = b.choice->PriorMean();
    if (!mean) throw InputError(file, "key priors." + b.name + ".mean", "a prior needs a mean (or a nominal value)");
    ceres::CostFunction* cf;
    if (b.manifold == ManifoldKind::kQuaternion)
      cf = RotationPrior::Create(ExpQ(Eigen::Vector3d(mean->head<3>())), sigma.head<3>());
    else
      cf = new VectorPrior(*mean, sigma);
    AddResidual(cf, {b.data}, Family::kPrior);
  }
}

void Problem::AddHoldPriors() {
  for (auto& b : table_.blocks()) {
    if (!b.used || b.held_sigma.empty()) continue;
    Eigen::VectorXd sigma = Eigen::VectorXd::Constant(b.tangent_size(), 1e12);
    for (const auto& [i, sg] : b.held_sigma) sigma[i] = sg;
    ceres::CostFunction* cf;
    if (b.manifold == ManifoldKind::kQuaternion)
      cf = RotationPrior::Create(QuatFromArray(b.data), Eigen::Vector3d(sigma.head<3>()));
    else
      cf = new VectorPrior(Eigen::Map<const Eigen::VectorXd>(b.data, b.ambient), sigma);
    AddResidual(cf, {b.data}, Family::kPrior);
  }
}

void Problem::AddPrior(double* data, const Eigen::VectorXd& mean, const Eigen::VectorXd& sigma) {
  AddResidual(new VectorPrior(mean, sigma), {data}, Family::kPrior);
}

void Problem::Finalize() {
  table_.Finalize(problem_.get());
  for (ResidualRecord& r : records_) {
    r.blocks.resize(r.params.size());
    for (size_t b = 0; b < r.params.size(); ++b) r.blocks[b] = table_.Find(r.params[b]);
  }
}

}  // namespace rigcal
