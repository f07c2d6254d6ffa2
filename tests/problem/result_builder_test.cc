// The result builder, the observability path and the convergence policy of the problem layer on hand-made inputs
// whose answers are known.
#include "rigcal/problem/result_builder.h"

#include <gtest/gtest.h>

#include <cmath>

#include "rigcal/core/error.h"
#include "rigcal/problem/common.h"
#include "rigcal/problem/convergence.h"

namespace rigcal {
namespace {

Estimate Named(const std::string& n, double v) {
  Estimate e;
  e.name = n;
  e.value = v;
  return e;
}

TEST(ResultBuilder, StatusesSigmasAndDerivedScalars) {
  // Coordinates a (sigma 0.1), b (sigma 0.2, correlated 0.5 with a), c unobservable (no information).
  Eigen::MatrixXd C(2, 2);
  C << 0.01, 0.5 * 0.1 * 0.2, 0.5 * 0.1 * 0.2, 0.04;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3, 3);
  S.topLeftCorner(2, 2) = C.inverse();
  const Marginal m = Marginalise(S, {"a", "b", "c"}, 1e-10);
  ASSERT_EQ(m.observable, (std::vector<bool>{true, true, false}));
  EXPECT_EQ(m.observability["unobservable"][0].as<std::string>(), "c");
  Result r;
  for (const char* n : {"a", "b", "c", "sum", "held_one", "const"}) r.estimates.push_back(Named(n, 1.0));
  HoldSet holds("fix", 1.0);
  holds.Add(Hold{"held_one", 0.0, {}, "test"});
  // sum = a + 2 b: variance 0.01 + 4 * 0.04 + 4 * 0.01 = 0.21.
  const DerivedTerms derived = [](const std::string& n) {
    return n == "sum" ? std::vector<std::pair<std::string, double>>{{"a", 1.0}, {"b", 2.0}}
                      : std::vector<std::pair<std::string, double>>{};
  };
  FillEstimates(m, &holds, derived, &r);
  EXPECT_EQ(r.estimates[0].status, "estimated");
  EXPECT_NEAR(*r.estimates[0].sigma, 0.1, 1e-12);
  EXPECT_NEAR(*r.estimates[1].sigma, 0.2, 1e-12);
  EXPECT_EQ(r.estimates[2].status, "unobservable");
  EXPECT_FALSE(r.estimates[2].sigma);
  EXPECT_EQ(r.estimates[3].status, "estimated");
  EXPECT_NEAR(*r.estimates[3].sigma, std::sqrt(0.21), 1e-12);
  EXPECT_EQ(r.estimates[4].status, "held");
  EXPECT_EQ(r.estimates[5].status, "fixed");
  EXPECT_EQ(r.covariance_names, (std::vector<std::string>{"a", "b", "sum"}));
  EXPECT_NEAR(r.covariance(0, 2), 0.01 + 2 * 0.01, 1e-12);  // cov(a, a + 2b)
  EXPECT_EQ(holds.ToYaml()[0]["name"].as<std::string>(), "held_one");
  // A covariance scale (noise estimated from the residuals) scales the sigmas by its square root.
  Result r2 = r;
  FillEstimates(m, nullptr, derived, &r2, 4.0);
  EXPECT_NEAR(*r2.estimates[0].sigma, 0.2, 1e-12);
  EXPECT_EQ(r2.estimates[4].status, "fixed");
}

TEST(ResultBuilder, ResidualStatisticsAndVarianceFactor) {
  ResidualStats st;
  const RobustLoss huber{LossType::kHuber, 3.0};
  // Corners (2 components, sigma 0.5 px): errors (0.3, 0.4) and (3, 0): the second is beyond 3 sigma.
  st.Add(sensor_key::kCamera, "px", 0.25, 2, 0.5, &huber);
  st.Add(sensor_key::kCamera, "px", 9.0, 2, 0.5, &huber);
  st.Add(sensor_key::kGyro, "rad/s", 3e-4, 3, 0.01);
  const auto out = st.Finish();
  ASSERT_EQ(out.size(), 2u);
  const SensorResiduals& c = out.at("camera");
  EXPECT_EQ(c.count, 2);
  EXPECT_NEAR(c.rms, std::sqrt(9.25 / 4), 1e-12);
  EXPECT_NEAR(c.max, 3.0, 1e-12);
  EXPECT_EQ(c.outliers, 1);
  EXPECT_NEAR(c.normalized_rms, std::sqrt(9.25 / 0.25 / 4), 1e-12);
  EXPECT_EQ(out.at("gyro").unit, "rad/s");
  EXPECT_NEAR(VarianceFactor(50.0, 60, 10), 1.0, 1e-15);
  EXPECT_EQ(VarianceFactor(50.0, 10, 10), 0.0);
}

ceres::Solver::Summary Summary(ceres::TerminationType t, double last_rel) {
  ceres::Solver::Summary s;
  s.termination_type = t;
  s.final_cost = 1.0;
  ceres::IterationSummary i0, i1;
  i0.iteration = 0;
  i0.step_is_successful = true;
  i1.iteration = 1;
  i1.step_is_successful = true;
  i1.cost = 1.0;
  i1.cost_change = last_rel / (1.0 - last_rel);  // relative to the cost before the step
  s.iterations = {i0, i1};
  return s;
}

TEST(Convergence, OnePolicy) {
  EXPECT_NO_THROW(CheckConvergence(Summary(ceres::CONVERGENCE, 0.1), 10));
  EXPECT_NO_THROW(CheckConvergence(Summary(ceres::NO_CONVERGENCE, 1e-7), 10));  // settled: a warning
  EXPECT_THROW(CheckConvergence(Summary(ceres::NO_CONVERGENCE, 1e-3), 10), SolveError);
  EXPECT_THROW(CheckConvergence(Summary(ceres::FAILURE, 0.0), 10), SolveError);
  ceres::Solver::Summary nan = Summary(ceres::CONVERGENCE, 0.0);
  nan.final_cost = NAN;
  EXPECT_THROW(ThrowOnFailure(nan), SolveError);
  EXPECT_NEAR(LastRelativeDecrease(Summary(ceres::CONVERGENCE, 1e-7)), 1e-7, 1e-12);
}

TEST(Common, MedianAndPoses) {
  EXPECT_EQ(Median({}), 0.0);
  EXPECT_EQ(Median({3, 1, 2}), 2.0);
  EXPECT_EQ(Median({4, 1, 3, 2}), 3.0);
  const Pose T = Pose::FromRotVec(Eigen::Vector3d(0.1, 0.2, -0.3), Eigen::Vector3d(1, 2, 3));
  double q[4], p[3];
  SetPose(T, q, p);
  const Pose U = GetPose(q, p);
  EXPECT_LT((U.p - T.p).norm(), 1e-15);
  EXPECT_LT(std::abs(U.q.angularDistance(T.q)), 1e-12);
}

}  // namespace
}  // namespace rigcal
