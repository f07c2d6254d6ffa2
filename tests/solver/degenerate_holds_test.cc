// The hold choice and the tie analysis of degenerate motion (solver/degenerate.h) on information matrices built by
// hand, where what is undetermined, what is weak and what rests on a held value are known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "rigcal/problem/observability.h"

namespace rigcal {
namespace {

// One scalar measurement a . x with standard deviation sigma, added to the information.
void AddMeasurement(Eigen::MatrixXd* S, const Eigen::VectorXd& a, double sigma) {
  *S += a * a.transpose() / (sigma * sigma);
}

// Five coordinates:
//   0 T_tool_cam.tz, 1 T_base_target.tz: only their difference is measured (a hand-eye / target-depth gauge),
//   2 T_base_target.tx: measured only together with the target depth (tx + tz),
//   3 imu.gyro.M00: measured with sigma 0.05 (5 x its weak threshold 0.01),
//   4 camera.fx: measured with sigma 0.2 px (its weak threshold is 1 px).
// Null direction: (1, 1, -1, 0, 0).
struct Toy {
  std::vector<std::string> names{"T_tool_cam.tz", "T_base_target.tz", "T_base_target.tx", "imu.gyro.M00",
                                 "camera.fx"};
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(5, 5);
  Toy() {
    Eigen::VectorXd a = Eigen::VectorXd::Zero(5);
    a << 1, -1, 0, 0, 0;
    AddMeasurement(&S, a, 1e-4);
    a << 0, 1, 1, 0, 0;
    AddMeasurement(&S, a, 1e-4);
    a << 0, 0, 0, 1, 0;
    AddMeasurement(&S, a, 0.05);
    a << 0, 0, 0, 0, 1;
    AddMeasurement(&S, a, 0.2);
  }
};

const Hold* FindHold(const std::vector<Hold>& h, const std::string& name) {
  for (const auto& x : h)
    if (x.name == name) return &x;
  return nullptr;
}

TEST(DegenerateHolds, ConditionalCovarianceOfAKnownPair) {
  Eigen::MatrixXd S(2, 2);
  S << 4.0, 1.0, 1.0, 2.0;
  const Eigen::MatrixXd c = ConditionalCovariance(S, {0}, 1e-12, nullptr);
  ASSERT_EQ(c.rows(), 1);
  EXPECT_NEAR(c(0, 0), 0.25, 1e-14);  // the other held: 1 / S_00
  const Eigen::MatrixXd full = ConditionalCovariance(S, {0, 1}, 1e-12, nullptr);
  EXPECT_NEAR((full * S - Eigen::Matrix2d::Identity()).norm(), 0.0, 1e-12);
  // A singular pair: the null direction is reported and left out.
  Eigen::MatrixXd N(2, 2);
  N << 1.0, -1.0, -1.0, 1.0;
  std::vector<Eigen::VectorXd> null;
  ConditionalCovariance(N, {0, 1}, 1e-9, &null);
  ASSERT_EQ(null.size(), 1u);
  EXPECT_NEAR(std::abs(null[0][0] / null[0][1]), 1.0, 1e-9);
}

TEST(DegenerateHolds, OneCoordinatePerNullDirectionThenTheWeakOnes) {
  const Toy t;
  const std::vector<Hold> h = ChooseHolds(t.S, t.names, 1e-6, 3.0, {}, true);
  int gauge = 0;
  for (int k = 0; k < 3; ++k) gauge += FindHold(h, t.names[k]) != nullptr;
  EXPECT_EQ(gauge, 1) << "one coordinate of the null direction";
  const Hold* m = FindHold(h, "imu.gyro.M00");
  ASSERT_NE(m, nullptr) << "sigma 5 x its weak threshold, above weak_factor 3";
  EXPECT_EQ(m->reason.rfind("weak", 0), 0u) << m->reason;
  EXPECT_EQ(FindHold(h, "camera.fx"), nullptr);
  EXPECT_EQ(h.size(), 2u);
  // The null direction's hold names the direction's parameters.
  for (const auto& x : h)
    if (x.name != "imu.gyro.M00") EXPECT_EQ(x.direction.size(), 3u);
  // weak_factor 10: M00 is left free; 0 turns the weak step off.
  EXPECT_EQ(FindHold(ChooseHolds(t.S, t.names, 1e-6, 10.0, {}, true), "imu.gyro.M00"), nullptr);
  EXPECT_EQ(ChooseHolds(t.S, t.names, 1e-6, 0.0, {}, true).size(), 1u);
}

TEST(DegenerateHolds, AForcedHoldCoversItsNullDirection) {
  const Toy t;
  const std::vector<Hold> h = ChooseHolds(t.S, t.names, 1e-6, 3.0, {{"T_base_target.tz", "given"}}, true);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0].name, "T_base_target.tz");
  EXPECT_EQ(h[0].reason, "given");
  EXPECT_EQ(h[1].name, "imu.gyro.M00");
}

TEST(DegenerateHolds, WhatRestsOnAHeldValueIsNamedWithItsReleasedSigma) {
  const Toy t;
  const std::vector<Hold> h = ChooseHolds(t.S, t.names, 1e-6, 3.0, {{"T_tool_cam.tz", "given"}}, true);
  const std::vector<Tie> ties = FindTies(t.S, t.names, 1e-6, 3.0, h);
  auto find = [&](const std::string& n) -> const Tie* {
    for (const auto& x : ties)
      if (x.name == n) return &x;
    return nullptr;
  };
  // T_tool_cam.tz held: T_base_target.tz = tz_tc + d and tx = m - tz_bt follow it one to one; released with a
  // prior of 3 x 5 mm on tz_tc, both get sigma 15 mm (plus their own 0.1 mm / 0.14 mm).
  const Tie* bz = find("T_base_target.tz");
  const Tie* bx = find("T_base_target.tx");
  ASSERT_NE(bz, nullptr);
  ASSERT_NE(bx, nullptr);
  EXPECT_NEAR(bz->sigma, 1e-4, 1e-9);
  EXPECT_NEAR(bx->sigma, std::sqrt(2.0) * 1e-4, 1e-9);
  EXPECT_NEAR(bz->sigma_released, std::sqrt(0.015 * 0.015 + 1e-8), 1e-9);
  EXPECT_NEAR(bx->sigma_released, std::sqrt(0.015 * 0.015 + 2e-8), 1e-9);
  EXPECT_EQ(find("camera.fx"), nullptr) << "independent of the held values";
  EXPECT_EQ(ties.size(), 2u);
}

}  // namespace
}  // namespace rigcal
