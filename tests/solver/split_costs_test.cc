// The split cost functions (stage-wise chain rule) against autodiff of the
// reference functors: same residuals and the same Jacobians, clock block included.
#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include <random>

#include "rigcal/core/pose.h"
#include "rigcal/residuals/rig_image_residual.h"
#include "rigcal/residuals/split_costs.h"

namespace rigcal {
namespace {

struct Blocks {
  std::vector<std::vector<double>> data;
  std::vector<double*> ptrs;
};

Blocks RandomBlocks(const std::vector<int>& sizes, std::mt19937* rng, const std::vector<std::vector<double>>& fixed) {
  std::normal_distribution<double> n(0.0, 1.0);
  Blocks b;
  b.data.resize(sizes.size());
  for (size_t i = 0; i < sizes.size(); ++i) {
    if (i < fixed.size() && !fixed[i].empty()) {
      b.data[i] = fixed[i];
    } else {
      b.data[i].resize(sizes[i]);
      for (auto& v : b.data[i]) v = 0.01 * n(*rng);
    }
  }
  for (auto& d : b.data) b.ptrs.push_back(d.data());
  return b;
}

// Unit quaternions near a given rotation for blocks flagged as quaternions.
void MakeQuaternions(Blocks* b, const std::vector<int>& quat_blocks, std::mt19937* rng, double spread) {
  std::normal_distribution<double> n(0.0, spread);
  for (int i : quat_blocks) {
    const Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(n(*rng), n(*rng), n(*rng)));
    b->data[i] = {q.x(), q.y(), q.z(), q.w()};
  }
}

void ExpectSameEvaluation(const ceres::CostFunction& a, const ceres::CostFunction& b, const Blocks& x) {
  const int m = a.num_residuals();
  ASSERT_EQ(m, b.num_residuals());
  const auto& sizes = a.parameter_block_sizes();
  std::vector<std::vector<double>> ja(sizes.size()), jb(sizes.size());
  std::vector<double*> pa, pb;
  for (size_t i = 0; i < sizes.size(); ++i) {
    ja[i].resize(m * sizes[i]);
    jb[i].resize(m * sizes[i]);
    pa.push_back(ja[i].data());
    pb.push_back(jb[i].data());
  }
  std::vector<double> ra(m), rb(m);
  ASSERT_TRUE(a.Evaluate(x.ptrs.data(), ra.data(), pa.data()));
  ASSERT_TRUE(b.Evaluate(x.ptrs.data(), rb.data(), pb.data()));
  for (int i = 0; i < m; ++i) EXPECT_NEAR(ra[i], rb[i], 1e-12 * (1 + std::abs(ra[i])));
  // Every Jacobian entry to 1e-9 of its row's scale (the largest entry of the row over all blocks).
  for (int i = 0; i < m; ++i) {
    double scale = 1e-300;
    for (size_t k = 0; k < sizes.size(); ++k)
      for (int c = 0; c < sizes[k]; ++c) scale = std::max(scale, std::abs(ja[k][i * sizes[k] + c]));
    for (size_t k = 0; k < sizes.size(); ++k)
      for (int c = 0; c < sizes[k]; ++c)
        EXPECT_NEAR(ja[k][i * sizes[k] + c], jb[k][i * sizes[k] + c], 1e-9 * scale)
            << "row " << i << " block " << k << " entry " << c;
  }
}

// The spline stage (in closed form) against autodiff over all 29 variables at once, and the state without
// derivatives (costs evaluated without Jacobians) against both: knots up to ~1 rad apart, every derivative order,
// 1e-10 of each row's scale.
TEST(SplineStage, MatchesAutodiffOverAllVariables) {
  std::mt19937 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  constexpr int kCols = split_detail::kKnotVars + 1, kState = split_detail::kStateSize;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<std::vector<double>> k(8);
    Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(n(rng), n(rng), n(rng)));
    // Relative rotations of ~0.5 rad; in every fifth trial a robot at rest (two knots equal: Log's and Exp's series
    // branches) and in every seventh a rotation of 1e-9 rad between two knots.
    for (int i = 0; i < 4; ++i) {
      const double step = trial % 5 == 1 && i == 2 ? 0.0 : trial % 7 == 3 && i == 1 ? 2e-9 : 0.5;
      q = q * ExpQ(Eigen::Vector3d(step * n(rng), step * n(rng), step * n(rng)));
      if (trial % 3 == 0 && i == 2) q.coeffs() *= -1.0;  // the other sign of the same rotation
      k[i] = {q.x(), q.y(), q.z(), q.w()};
      k[4 + i] = {n(rng), n(rng), n(rng)};
    }
    double const* knots[8];
    for (int i = 0; i < 8; ++i) knots[i] = k[i].data();
    const double dt = 0.04 + 0.1 * uni(rng), t_seg = 3.0 * n(rng), t = t_seg + dt * uni(rng);
    for (int der : {0, 1, 2}) {
      double sa[kState], sb[kState], sc[kState], ja[kState * kCols], jb[kState * kCols];
      split_detail::SplineStageAutodiff(knots, t, t_seg, 1.0 / dt, der, sa, ja);
      split_detail::SplineStage(knots, t, t_seg, 1.0 / dt, der, sb, jb);
      split_detail::SplineState(knots, t, t_seg, 1.0 / dt, der, sc);
      for (int r = 0; r < kState; ++r) {
        double scale = 1e-300;
        for (int c = 0; c < kCols; ++c) scale = std::max(scale, std::abs(ja[r * kCols + c]));
        EXPECT_NEAR(sb[r], sa[r], 1e-12 * (1 + std::abs(sa[r]))) << "trial " << trial << " row " << r;
        EXPECT_NEAR(sc[r], sa[r], 1e-12 * (1 + std::abs(sa[r]))) << "trial " << trial << " row " << r;
        for (int c = 0; c < kCols; ++c)
          EXPECT_NEAR(jb[r * kCols + c], ja[r * kCols + c], 1e-10 * scale)
              << "trial " << trial << " derivatives " << der << " row " << r << " col " << c;
      }
    }
  }
}

// The split robot pose cost (its second stage in closed form) against autodiff of RobotPoseResidual: residuals and
// every knot block's Jacobian to 1e-9 of its scale, near the measurement (the loss quadratic) and far from it
// (Huber's linear part), with Cauchy's loss and none, and the residuals without Jacobians.
TEST(RobotPoseCost, MatchesAutodiffOfTheReferenceFunctor) {
  std::mt19937 rng(23);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Blocks x = RandomBlocks({4, 4, 4, 4, 3, 3, 3, 3}, &rng, {});
    MakeQuaternions(&x, {0, 1, 2, 3}, &rng, 0.6);
    const Pose measured(ExpQ(Eigen::Vector3d(Eigen::Vector3d(n(rng), n(rng), n(rng)) * (trial % 2 ? 1e-4 : 0.3))),
                        Eigen::Vector3d(0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng)));
    const RobustLoss loss = trial % 4 < 2   ? RobustLoss{LossType::kHuber, 3.0}
                            : trial % 4 == 2 ? RobustLoss{}
                                             : RobustLoss{LossType::kCauchy, 2.0};
    const RobotPoseResidual f(measured, std::uniform_real_distribution<double>(0, 1)(rng), 25.0, 1e-3, 1e-3, loss);
    RobotPoseCost fast(f);
    ceres::AutoDiffCostFunction<RobotPoseResidual, 6, 4, 4, 4, 4, 3, 3, 3, 3> ref(new RobotPoseResidual(f));
    std::vector<std::vector<double>> ja(8), jb(8);
    std::vector<double*> pa, pb;
    for (int b = 0; b < 8; ++b) {
      ja[b].resize(6 * (b < 4 ? 4 : 3));
      jb[b].resize(ja[b].size());
      pa.push_back(ja[b].data());
      pb.push_back(jb[b].data());
    }
    double ra[6], rb[6], rc[6];
    ASSERT_TRUE(ref.Evaluate(x.ptrs.data(), ra, pa.data()));
    ASSERT_TRUE(fast.Evaluate(x.ptrs.data(), rb, pb.data()));
    ASSERT_TRUE(fast.Evaluate(x.ptrs.data(), rc, nullptr));
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(rb[i], ra[i], 1e-12 * (1 + std::abs(ra[i])));
      EXPECT_NEAR(rc[i], ra[i], 1e-12 * (1 + std::abs(ra[i])));
      double scale = 1e-300;
      for (int b = 0; b < 8; ++b)
        for (int c = 0; c < (b < 4 ? 4 : 3); ++c) scale = std::max(scale, std::abs(ja[b][i * (b < 4 ? 4 : 3) + c]));
      for (int b = 0; b < 8; ++b)
        for (int c = 0; c < (b < 4 ? 4 : 3); ++c) {
          const int k = i * (b < 4 ? 4 : 3) + c;
          EXPECT_NEAR(jb[b][k], ja[b][k], 1e-9 * scale) << "trial " << trial << " row " << i << " block " << b;
        }
    }
  }
}

// ImuCost's closed-form kinematics and sensor stages against autodiff of ImuResidual over all 18 blocks: without a
// loss, Huber's quadratic part (scale 1e3) and its linear part (scale 2), Cauchy; quaternions unit and, in the odd
// trials, scaled off the unit sphere (ambient Jacobians hold for any q, as autodiff's do).
TEST(ImuCost, MatchesAutodiffOfTheReferenceFunctor) {
  std::mt19937 rng(3);
  const RobustLoss losses[4] = {{LossType::kNone, 1.0}, {LossType::kHuber, 1e3}, {LossType::kHuber, 2.0},
                                {LossType::kCauchy, 1.0}};
  for (int trial = 0; trial < 20; ++trial) {
    const RobustLoss& loss = losses[trial % 4];
    ImuResidual f(Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(0.2, 0.1, 9.7), 1.234, 1.2, 25.0, 0.01, 0.05,
                  9.81, loss, losses[(trial + 1) % 4]);
    ImuCost fast(f);
    ceres::AutoDiffCostFunction<ImuResidual, 6, 4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3, 9, 3, 6, 3, 2, 3> ref(
        new ImuResidual(f));
    std::vector<std::vector<double>> fixed(18);
    fixed[12] = {1.01, 0.01, -0.02, 0.0, 0.99, 0.01, 0.02, -0.01, 1.0};
    fixed[14] = {1.002, 0.001, 0.998, -0.002, 0.001, 1.001};
    fixed[16] = {0.02 * (trial % 3), -0.01 * (trial % 2)};
    fixed[17] = {0.01, 1e-5, 0.003};
    Blocks x = RandomBlocks(fast.parameter_block_sizes(), &rng, fixed);
    MakeQuaternions(&x, {0, 1, 2, 3, 8, 10}, &rng, 0.5);
    if (trial % 2)
      for (int k : {0, 2, 8, 10})
        for (auto& v : x.data[k]) v *= 1.0 + 0.01 * k;
    for (int k = 4; k < 8; ++k)
      for (auto& v : x.data[k]) v *= 30.0;  // knot positions ~0.3 m apart
    for (auto& v : x.data[11]) v *= 5.0;    // a lever arm of ~5 cm
    ExpectSameEvaluation(ref, fast, x);
  }
}

TEST(ImageCost, MatchesAutodiffOfTheReferenceFunctor) {
  std::mt19937 rng(5);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < 12; ++i) {
    pts.emplace_back(0.05 * (i % 4), 0.05 * (i / 4), 0.0);
    uv.emplace_back(600 + 10 * i, 500 - 7 * i);
  }
  // ImageCost's per-corner stage is in closed form (ProjectWithJacobian, the loss's 2 x 2 Jacobian): both lens
  // models, no loss, Huber's quadratic (scale 1e3) and linear parts (scale 3), Cauchy.
  const RobustLoss losses[4] = {{LossType::kNone, 1.0}, {LossType::kHuber, 1e3}, {LossType::kHuber, 3.0},
                                {LossType::kCauchy, 2.0}};
  for (int trial = 0; trial < 12; ++trial) {
    const LensModel lens = trial % 3 == 2 ? LensModel::kEquidistant : LensModel::kPinholeRadTan;
    // Odd trials: the eye-to-hand chain (T_cam_target = X^-1 T_base_tool Z; the target still 0.6 m in front).
    ImageResidual f(lens, pts, uv, 0.77, 0.75, 25.0, 0.5, losses[trial % 4], trial % 2 == 1);
    ImageCost fast(f);
    ceres::AutoDiffCostFunction<ImageResidual, ceres::DYNAMIC, 4, 4, 4, 4, 3, 3, 3, 3, 4, 3, 4, 3, kNumIntrinsics, 3>
        ref(new ImageResidual(f), f.num_residuals());
    std::vector<std::vector<double>> fixed(14);
    // The tool looks down (180 deg about x) from 0.6 m above the target; camera along tool z.
    fixed[9] = {0.01, -0.02, 0.05};
    fixed[11] = {0.0, 0.0, 0.0};
    fixed[12] = {650, 648, 640, 512, -0.1, 0.05, 1e-4, -2e-4, -0.01};
    if (lens == LensModel::kEquidistant) fixed[12] = {450, 452, 640, 512, 0.02, -0.01, 0.003, -0.001, 0.0};
    fixed[13] = {0.02, 1e-5, 0.004};
    Blocks x = RandomBlocks(fast.parameter_block_sizes(), &rng, fixed);
    std::normal_distribution<double> n(0.0, 0.05);
    for (int k = 0; k < 4; ++k) {
      const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())) *
                                   ExpQ(Eigen::Vector3d(n(rng), n(rng), n(rng)));
      x.data[k] = {q.x(), q.y(), q.z(), q.w()};
      x.data[4 + k] = {0.1 + n(rng), 0.1 + n(rng), 0.6 + n(rng)};
    }
    MakeQuaternions(&x, {8, 10}, &rng, 0.05);
    ExpectSameEvaluation(ref, fast, x);
  }
}


// Camera k of a rig (rig_image_residual.h): the blocks of one image at a typical pose (the tool 0.6 m above the
// target looking down, camera 1 12 cm beside camera 0), perturbed by the trial's random numbers.
Blocks RigBlocks(std::mt19937* rng) {
  std::vector<std::vector<double>> fixed(17);
  fixed[9] = {0.01, -0.02, 0.05};
  const Eigen::Quaterniond q0k = ExpQ(Eigen::Vector3d(0.01, -0.03, 0.02));
  fixed[10] = {q0k.x(), q0k.y(), q0k.z(), q0k.w()};
  fixed[11] = {0.12, 0.002, -0.001};
  fixed[13] = {0.0, 0.0, 0.0};
  fixed[14] = {655, 653, 630, 515, -0.11, 0.07, -2e-4, 5e-4, -0.02};
  fixed[15] = {0.02, 1e-5, 0.004};
  fixed[16] = {-0.003};
  Blocks x = RandomBlocks(std::vector<int>(std::begin(RigImageResidual::kBlockSizes),
                                           std::end(RigImageResidual::kBlockSizes)),
                          rng, fixed);
  std::normal_distribution<double> n(0.0, 0.05);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())) *
                                 ExpQ(Eigen::Vector3d(n(*rng), n(*rng), n(*rng)));
    x.data[k] = {q.x(), q.y(), q.z(), q.w()};
    x.data[4 + k] = {0.05 + n(*rng), 0.1 + n(*rng), 0.6 + n(*rng)};
  }
  MakeQuaternions(&x, {8, 12}, rng, 0.05);
  return x;
}

std::vector<Eigen::Vector3d> RigPoints() {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 12; ++i) pts.emplace_back(0.05 * (i % 4), 0.05 * (i / 4), 0.0);
  return pts;
}
std::vector<Eigen::Vector2d> RigPixels() {
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < 12; ++i) uv.emplace_back(500 + 10 * i, 500 - 7 * i);
  return uv;
}

// Known value: camera k's residuals are ImageCost's for T_X_camk = T_X_cam0 T_cam0_camk composed with Pose's own
// arithmetic, and the clock (offset, drift, camera k's latency); camera 0's latency in the clock block plays no part.
TEST(RigImageCost, IsTheImageCostOfTheComposedCameraWithItsOwnLatency) {
  std::mt19937 rng(41);
  for (int trial = 0; trial < 4; ++trial) {
    const ImageResidual f(LensModel::kPinholeRadTan, RigPoints(), RigPixels(), 0.77, 0.75, 25.0, 0.5,
                          RobustLoss{LossType::kHuber, 3.0}, trial % 2 == 1);
    const RigImageCost rig(f);
    const ImageCost one(f);
    Blocks x = RigBlocks(&rng);
    const Pose T_x0(QuatFromArray(x.ptrs[8]), Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(x.ptrs[9])));
    const Pose T_0k(QuatFromArray(x.ptrs[10]), Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(x.ptrs[11])));
    const Pose T_xk = T_x0 * T_0k;
    const double q_xk[4] = {T_xk.q.x(), T_xk.q.y(), T_xk.q.z(), T_xk.q.w()};
    const double clock_k[3] = {x.ptrs[15][0], x.ptrs[15][1], x.ptrs[16][0]};
    const double* xi[14] = {x.ptrs[0], x.ptrs[1], x.ptrs[2], x.ptrs[3], x.ptrs[4],  x.ptrs[5],  x.ptrs[6],
                            x.ptrs[7], q_xk,      T_xk.p.data(), x.ptrs[12], x.ptrs[13], x.ptrs[14], clock_k};
    const int m = f.num_residuals();
    std::vector<double> ra(m), rb(m);
    ASSERT_TRUE(rig.Evaluate(x.ptrs.data(), ra.data(), nullptr));
    ASSERT_TRUE(one.Evaluate(xi, rb.data(), nullptr));
    for (int i = 0; i < m; ++i) EXPECT_NEAR(ra[i], rb[i], 1e-9) << "row " << i;
    // Camera 0's latency changed: camera k's residuals stay; camera k's latency changed: they move.
    x.data[15][2] += 0.01;
    std::vector<double> rc(m);
    ASSERT_TRUE(rig.Evaluate(x.ptrs.data(), rc.data(), nullptr));
    for (int i = 0; i < m; ++i) EXPECT_EQ(rc[i], ra[i]) << "row " << i;
    x.data[16][0] += 0.01;
    ASSERT_TRUE(rig.Evaluate(x.ptrs.data(), rc.data(), nullptr));
    double moved = 0;
    for (int i = 0; i < m; ++i) moved = std::max(moved, std::abs(rc[i] - ra[i]));
    EXPECT_GT(moved, 1e-3);
  }
}

// The chain rule of RigImageCost against autodiff through the whole chain (RigImageResidual), eye-in-hand and
// eye-to-hand, and against central differences of its own residuals in every ambient coordinate of every block.
TEST(RigImageCost, JacobiansMatchAutodiffAndCentralDifferences) {
  std::mt19937 rng(43);
  for (int trial = 0; trial < 6; ++trial) {
    const ImageResidual f(LensModel::kPinholeRadTan, RigPoints(), RigPixels(), 0.77, 0.75, 25.0, 0.5,
                          RobustLoss{LossType::kHuber, 3.0}, trial % 2 == 1);
    const RigImageCost fast(f);
    std::unique_ptr<ceres::CostFunction> ref(RigImageResidual::Create(f));
    Blocks x = RigBlocks(&rng);
    ExpectSameEvaluation(*ref, fast, x);
    const int m = fast.num_residuals();
    const auto& sizes = fast.parameter_block_sizes();
    std::vector<std::vector<double>> jac(sizes.size());
    std::vector<double*> pj;
    for (size_t b = 0; b < sizes.size(); ++b) {
      jac[b].resize(m * sizes[b]);
      pj.push_back(jac[b].data());
    }
    std::vector<double> r0(m), rp(m), rm(m);
    ASSERT_TRUE(fast.Evaluate(x.ptrs.data(), r0.data(), pj.data()));
    for (size_t b = 0; b < sizes.size(); ++b)
      for (int c = 0; c < sizes[b]; ++c) {
        const double h = 1e-6 * std::max(1.0, std::abs(x.data[b][c]));
        const double keep = x.data[b][c];
        x.data[b][c] = keep + h;
        ASSERT_TRUE(fast.Evaluate(x.ptrs.data(), rp.data(), nullptr));
        x.data[b][c] = keep - h;
        ASSERT_TRUE(fast.Evaluate(x.ptrs.data(), rm.data(), nullptr));
        x.data[b][c] = keep;
        for (int i = 0; i < m; ++i) {
          const double num = (rp[i] - rm[i]) / (2 * h), an = jac[b][i * sizes[b] + c];
          EXPECT_NEAR(an, num, 1e-5 * std::max(1.0, std::abs(num)))
              << "trial " << trial << " block " << b << " entry " << c << " row " << i;
        }
      }
  }
}

}  // namespace
}  // namespace rigcal
