// The simulated trajectory's analytic derivatives against central finite differences of its own poses.
#include "rigcal/sim/trajectory.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rigcal/core/lie.h"

namespace rigcal {
namespace {

Pose TestHome() {
  return Pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())) *
                  Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
              Eigen::Vector3d(0.7, 0.2, 0.65));
}

// Times covering every kind of segment, their ramps and the rest before and after.
std::vector<double> SampleTimes(const SimTrajectory& traj) {
  std::vector<double> ts;
  for (const ProtocolSegment& s : traj.protocol()) {
    for (double f : {0.013, 0.09, 0.31, 0.5, 0.77, 0.985}) ts.push_back(s.start + f * s.duration);
    ts.push_back(s.start + 0.37);               // inside the start ramp
    ts.push_back(s.start + s.duration - 0.61);  // inside the end ramp
  }
  ts.push_back(-0.5);
  ts.push_back(traj.duration() + 0.5);
  return ts;
}

// Central differences: first derivatives with h = 1e-4 s (truncation h^2/6 f^(3) ~ 1e-8, rounding ~ 1e-12);
// the second derivative of the position Richardson-extrapolated from h = 2e-3 and 1e-3 s (error O(h^4)).
Eigen::Vector3d SecondDifference(const SimTrajectory& traj, double t, double h) {
  auto d2 = [&](double k) {
    return Eigen::Vector3d(
        (traj.Evaluate(t + k).T_base_tool.p - 2 * traj.Evaluate(t).T_base_tool.p + traj.Evaluate(t - k).T_base_tool.p) /
        (k * k));
  };
  return (4.0 * d2(h) - d2(2 * h)) / 3.0;
}

Eigen::Vector3d BodyRateFd(const SimTrajectory& traj, double t, double h) {
  // R(t-h)^T R(t+h) = Exp(2 h w) + O(h^3).
  return LogQ(Eigen::Quaterniond(traj.Evaluate(t - h).T_base_tool.q.conjugate() * traj.Evaluate(t + h).T_base_tool.q)) /
         (2 * h);
}

TEST(SimTrajectory, DerivativesMatchCentralFiniteDifferences) {
  const SimTrajectory traj(TrajectoryOptions(), TestHome());
  const double h = 1e-4;
  for (const double t : SampleTimes(traj)) {
    const ToolState s = traj.Evaluate(t);
    const ToolState sm = traj.Evaluate(t - h), sp = traj.Evaluate(t + h);
    const Eigen::Vector3d v_fd = (sp.T_base_tool.p - sm.T_base_tool.p) / (2 * h);
    const Eigen::Vector3d alpha_fd = (sp.w_tool - sm.w_tool) / (2 * h);
    EXPECT_LT((s.v_base - v_fd).norm(), 1e-7) << "t = " << t;
    EXPECT_LT((s.a_base - SecondDifference(traj, t, 1e-3)).norm(), 1e-6) << "t = " << t;
    EXPECT_LT((s.w_tool - BodyRateFd(traj, t, h)).norm(), 1e-7) << "t = " << t;
    EXPECT_LT((s.alpha_tool - alpha_fd).norm(), 1e-6) << "t = " << t;  // ramps: larger 3rd derivative
  }
}

// The experiment rotates about all three axes at once, where the recursion's cross terms matter.
TEST(SimTrajectory, AngularRateOfCombinedRotationsMatchesFiniteDifferences) {
  TrajectoryOptions o;
  o.experiment_rotation_amplitude = 0.8;
  o.experiment_max_frequency = 1.0;
  const SimTrajectory traj(o, TestHome());
  const ProtocolSegment exp = traj.protocol().back();
  ASSERT_EQ(exp.kind, "experiment");
  const double h = 1e-4;
  double max_cross = 0.0;
  for (int k = 1; k < 60; ++k) {
    const double t = exp.start + k * exp.duration / 60.0;
    const ToolState s = traj.Evaluate(t), sm = traj.Evaluate(t - h), sp = traj.Evaluate(t + h);
    EXPECT_LT((s.w_tool - BodyRateFd(traj, t, h)).norm(), 1e-6) << "t = " << t;
    EXPECT_LT((s.alpha_tool - (sp.w_tool - sm.w_tool) / (2 * h)).norm(), 1e-6) << "t = " << t;
    max_cross = std::max(max_cross, s.w_tool.norm());
  }
  EXPECT_GT(max_cross, 0.5);  // the test did exercise fast combined rotation
}

TEST(SimTrajectory, RestsAtHomeOutsideTheProgramAndIsSmoothAtSegmentEnds) {
  const Pose home = TestHome();
  const SimTrajectory traj(TrajectoryOptions(), home);
  for (const double t : {-2.0, 0.0, traj.duration(), traj.duration() + 3.0}) {
    const ToolState s = traj.Evaluate(t);
    EXPECT_LT((s.T_base_tool.p - home.p).norm(), 1e-15);
    EXPECT_LT(RotationErrorLeft(home.q, s.T_base_tool.q).norm(), 1e-15);
    EXPECT_EQ(s.v_base.norm() + s.a_base.norm() + s.w_tool.norm() + s.alpha_tool.norm(), 0.0);
  }
  // Velocity and acceleration continuous (they vanish) on both sides of every segment boundary.
  for (const ProtocolSegment& seg : traj.protocol()) {
    for (const double t : {seg.start + 1e-4, seg.start + seg.duration - 1e-4}) {
      const ToolState s = traj.Evaluate(t);
      EXPECT_LT(s.v_base.norm() + s.w_tool.norm(), 1e-9) << seg.kind << " " << seg.axis << " t = " << t;
      EXPECT_LT(s.a_base.norm() + s.alpha_tool.norm(), 1e-5) << seg.kind << " " << seg.axis << " t = " << t;
    }
  }
}

TEST(SimTrajectory, DefaultProgramIsTheSeedsExperiment) {
  const SimTrajectory traj(TrajectoryOptions(), TestHome());
  const auto prot = traj.protocol();
  ASSERT_GE(prot.size(), 9u);
  EXPECT_EQ(prot[0].kind, "time_sync");
  EXPECT_EQ(prot[0].axis, "x");
  EXPECT_DOUBLE_EQ(prot[0].start, 0.0);
  EXPECT_DOUBLE_EQ(prot[0].duration, 4.0);
  EXPECT_EQ(prot[1].kind, "still");
  EXPECT_DOUBLE_EQ(prot[1].duration, 2.0);
  std::vector<std::string> axes;
  for (const auto& s : prot)
    if (s.kind == "axis") {
      axes.push_back(s.axis);
      EXPECT_DOUBLE_EQ(s.duration, 60.0);
      EXPECT_DOUBLE_EQ(s.frequency, 0.25);
    }
  EXPECT_EQ(axes, (std::vector<std::string>{"x", "y", "z", "roll", "pitch", "yaw"}));
  EXPECT_EQ(prot.back().kind, "experiment");
  EXPECT_NEAR(traj.duration(), 430.0, 5.0);
  // Segments are contiguous and in order.
  for (size_t i = 1; i < prot.size(); ++i) EXPECT_NEAR(prot[i].start, prot[i - 1].start + prot[i - 1].duration, 1e-12);

  // The time-sync sine moves along base x only; a roll segment rotates about tool x only.
  const ToolState sync = traj.Evaluate(2.0 + 0.3);
  EXPECT_GT(std::abs(sync.v_base.x()), 0.1);
  EXPECT_LT(std::abs(sync.v_base.y()) + std::abs(sync.v_base.z()) + sync.w_tool.norm(), 1e-12);
  for (const auto& s : prot) {
    if (s.axis != "roll") continue;
    const ToolState r = traj.Evaluate(s.start + 0.3 * s.duration);
    EXPECT_GT(std::abs(r.w_tool.x()), 0.05);
    EXPECT_LT(std::abs(r.w_tool.y()) + std::abs(r.w_tool.z()) + r.v_base.norm(), 1e-12);
  }
}

TEST(SimTrajectory, DegenerateMotionsContainOnlyTheirDegreesOfFreedom) {
  for (const MotionKind m : {MotionKind::kPureTranslation, MotionKind::kNoTranslation, MotionKind::kSingleAxisRotation,
                             MotionKind::kStatic}) {
    TrajectoryOptions o;
    o.motion = m;
    const SimTrajectory traj(o, TestHome());
    double max_w = 0, max_v = 0, max_wxy = 0;
    for (double t = 0; t < traj.duration(); t += 0.05) {
      const ToolState s = traj.Evaluate(t);
      max_w = std::max(max_w, s.w_tool.norm());
      max_v = std::max(max_v, s.v_base.norm());
      max_wxy = std::max(max_wxy, s.w_tool.head<2>().norm());
    }
    const std::string name = MotionKindName(m);
    EXPECT_EQ(MotionKindFromString(name), m);
    if (m == MotionKind::kPureTranslation) {
      EXPECT_EQ(max_w, 0.0) << name;
      EXPECT_GT(max_v, 0.1) << name;
    } else if (m == MotionKind::kStatic) {
      EXPECT_EQ(max_w + max_v, 0.0) << name;
    } else {
      EXPECT_EQ(max_v, 0.0) << name;
      EXPECT_GT(max_w, 0.1) << name;
      if (m == MotionKind::kSingleAxisRotation) EXPECT_EQ(max_wxy, 0.0) << name;
    }
  }
}

}  // namespace
}  // namespace rigcal
