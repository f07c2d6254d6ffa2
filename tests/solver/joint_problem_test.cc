// JointProblem::Renoise (src/solver/joint_problem.h): the whitening set in place gives the residuals and Jacobians
// of a problem built with that noise, to the bit, for every family (robot poses, corners of cameras 0 and 1, IMU
// triads, the bias walks' priors); a clock that moved a measurement to another spline segment refuses it.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "joint_problem.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/init.h"

namespace rigcal {
namespace {

const std::string kTiny = std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml";
const std::string kJoint = std::string(RIGCAL_SOURCE_DIR) + "/configs/joint.yaml";

struct Rig {
  Dataset d;
  JointConfig c;
  CalibState s;
};

// The tiny seed experiment shortened to 8 s (robot, camera, IMU), with a second camera that sees camera 0's corners
// (its own pixel noise in the whitening), the state initialised from the data and both bias walks on 3 knots.
Rig MakeRig() {
  SimConfig sc = LoadSimConfig(kTiny);
  sc.seed = 5;
  sc.quiet = true;
  sc.trajectory.axis_duration = 2.0;
  sc.trajectory.axis_frequency = 0.5;
  sc.trajectory.experiment_duration = 8.0;
  Rig rig;
  rig.d = Simulate(sc).dataset;
  CameraData second;
  second.spec = rig.d.camera;
  second.images = rig.d.images;
  rig.d.more_cameras.push_back(second);
  rig.c = LoadJointConfig(kJoint);
  rig.c.quiet = true;
  InitReport report;
  InitIntrinsics(rig.d, rig.c, &rig.s, &report);
  InitExtraCameras(rig.d, rig.c, &rig.s, true);
  FitSplineToRobot(rig.d, rig.c, rig.d.noise, &rig.s, &report);
  const double t0 = rig.s.PcTime(rig.d.imu.front().stamp_ns), t1 = rig.s.PcTime(rig.d.imu.back().stamp_ns);
  for (BiasWalk* w : {&rig.s.gyro_walk, &rig.s.accel_walk}) {
    w->t0 = t0;
    w->dt = (t1 - t0) / 2;
    w->rest.assign(2, {1e-3, -2e-3, 3e-3});
  }
  return rig;
}

// The dataset's whitening with the walks' densities (the simulated dataset states none; the solver's come from
// its configuration).
NoiseStd Noise(const Rig& rig) {
  NoiseStd n = Whitening(rig.d, rig.d.noise);
  n.gyro_walk = 1e-4;
  n.accel_walk = 2e-3;
  return n;
}

// Every record's residuals and Jacobians (all blocks) at the current state, one vector per record.
std::vector<std::vector<double>> Evaluations(const Problem& p) {
  std::vector<std::vector<double>> out;
  for (const ResidualRecord& r : p.records()) {
    const int m = r.cost->num_residuals();
    const std::vector<int32_t>& sizes = r.cost->parameter_block_sizes();
    std::vector<double> v(m);
    std::vector<std::vector<double>> jac(sizes.size());
    std::vector<double*> jp(sizes.size());
    for (size_t b = 0; b < sizes.size(); ++b) {
      jac[b].assign(static_cast<size_t>(m) * sizes[b], 0.0);
      jp[b] = jac[b].data();
    }
    EXPECT_TRUE(r.cost->Evaluate(r.params.data(), v.data(), jp.data()));
    for (const auto& j : jac) v.insert(v.end(), j.begin(), j.end());
    out.push_back(v);
  }
  return out;
}

// How many records' evaluations differ (in any bit).
int Differing(const std::vector<std::vector<double>>& a, const std::vector<std::vector<double>>& b) {
  EXPECT_EQ(a.size(), b.size());
  int n = 0;
  for (size_t k = 0; k < std::min(a.size(), b.size()); ++k) n += a[k] != b[k];
  return n;
}

TEST(JointProblemRenoise, GivesTheResidualsAndJacobiansOfAProblemBuiltWithTheNoise) {
  Rig rig = MakeRig();
  const NoiseStd a = Noise(rig);
  ASSERT_EQ(a.cam_corner_px.size(), 1u);
  NoiseStd b = a;
  b.corner_px *= 1.7;
  b.cam_corner_px[0] *= 2.3;
  b.gyro *= 0.6;
  b.accel *= 3.1;
  b.robot_pos *= 1.3;
  b.robot_rot *= 0.8;
  b.gyro_walk = 2e-4;
  b.accel_walk = 5e-3;
  JointProblem renoised(rig.d, rig.c, a, &rig.s), built(rig.d, rig.c, b, &rig.s);
  const std::vector<std::vector<double>> before = Evaluations(renoised.problem());
  ASSERT_TRUE(renoised.Renoise(b));
  const std::vector<std::vector<double>> after = Evaluations(renoised.problem()), expected = Evaluations(built.problem());
  ASSERT_EQ(after.size(), expected.size());
  int changed[8] = {0}, records[8] = {0};
  for (size_t k = 0; k < after.size(); ++k) {
    const ResidualRecord& r = renoised.problem().records()[k];
    ASSERT_EQ(r.family, built.problem().records()[k].family);
    EXPECT_TRUE(after[k] == expected[k]) << "record " << k << " family " << static_cast<int>(r.family);
    const int f = r.camera == 1 ? 7 : static_cast<int>(r.family);  // camera 1's corners apart (Family has 7)
    ASSERT_LT(f, 7 + (r.camera == 1));
    ++records[f];
    if (after[k] != before[k]) ++changed[f];
  }
  // Each family's rows changed (the new noise reached them), and both cameras' corners.
  for (int i : {static_cast<int>(Family::kRobotPose), static_cast<int>(Family::kCorners), static_cast<int>(Family::kImu),
                static_cast<int>(Family::kGyroWalk), static_cast<int>(Family::kAccelWalk), 7}) {
    EXPECT_GT(records[i], 0) << "family " << i;
    EXPECT_EQ(changed[i], records[i]) << "family " << i;
  }
}

TEST(JointProblemRenoise, DropsTheInformationCacheAndRefusesWhenAMeasurementChangedSegment) {
  Rig rig = MakeRig();
  const NoiseStd a = Noise(rig);
  NoiseStd b = a;
  b.gyro *= 2;
  JointProblem p(rig.d, rig.c, a, &rig.s);
  const Information ia = p.ComputeInformation("schur");
  ASSERT_TRUE(p.Renoise(b));
  const Information ib = p.ComputeInformation("schur");
  JointProblem built(rig.d, rig.c, b, &rig.s);
  EXPECT_EQ(ib.S, built.ComputeInformation("schur").S);  // not the cached information of noise a
  EXPECT_GT((ib.S - ia.S).norm(), 1e-6 * ia.S.norm());
  // The clock moves by three knot spacings: the IMU samples now lie in other segments.
  const std::vector<std::vector<double>> kept = Evaluations(p.problem());
  const double offset = rig.s.clock[0];
  rig.s.clock[0] += 3 * rig.s.spline.dt;
  EXPECT_GT(p.SegmentChanges(), 0);
  NoiseStd c = b;
  c.gyro *= 2;
  EXPECT_FALSE(p.Renoise(c));
  rig.s.clock[0] = offset;
  EXPECT_EQ(Differing(Evaluations(p.problem()), kept), 0);  // the whitening left as it was
}

}  // namespace
}  // namespace rigcal
