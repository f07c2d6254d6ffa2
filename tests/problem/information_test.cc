// The information path of the problem layer (problem/information.h) against ceres::Covariance, the reference:
// small problems with calibration blocks (a quaternion and a vector with a fixed entry) and nuisance blocks that
// are either one pose per "image" (block diagonal) or a chain of states (banded).
#include "rigcal/problem/information.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <array>
#include <random>

#include "problem_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/residuals/prior_residual.h"

namespace rigcal {
namespace {

using problem_test::DirectObservation;
using problem_test::SetQuat;

// Points X_j seen from pose i: r = (q_i * (q_c * (k .* X_j)) + p_i - y_ij) / sigma. Blocks q_i, p_i, q_c, k.
struct PoseObservation {
  Eigen::Vector3d X, y;
  double sigma;
  template <typename T>
  bool operator()(const T* qi, const T* pi, const T* qc, const T* k, T* r) const {
    const Vec3<T> s(k[0] * T(X.x()), k[1] * T(X.y()), k[2] * T(X.z()));
    const Vec3<T> e = QuatFromArray(qi) * (QuatFromArray(qc) * s) + Vec3<T>(pi[0], pi[1], pi[2]);
    for (int a = 0; a < 3; ++a) r[a] = (e[a] - T(y[a])) / T(sigma);
    return true;
  }
};

// A chain of states: r = (x_{k+1} - x_k - v) / sigma and r = (q_c * x_k - y_k) / sigma.
struct Step {
  double sigma;
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* v, T* r) const {
    for (int a = 0; a < 3; ++a) r[a] = (x1[a] - x0[a] - v[a]) / T(sigma);
    return true;
  }
};
struct StateObservation {
  Eigen::Vector3d y;
  double sigma;
  template <typename T>
  bool operator()(const T* x, const T* qc, T* r) const {
    const Vec3<T> e = QuatFromArray(qc) * Vec3<T>(x[0], x[1], x[2]);
    for (int a = 0; a < 3; ++a) r[a] = (e[a] - T(y[a])) / T(sigma);
    return true;
  }
};

// f(q) = q * X.
struct Rot {
  Eigen::Vector3d X;
  template <typename T>
  bool operator()(const T* qq, T* r) const {
    const Vec3<T> e = QuatFromArray(qq) * X.cast<T>();
    for (int a = 0; a < 3; ++a) r[a] = e[a];
    return true;
  }
};

Eigen::Quaterniond RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 0.5);
  return ExpQ(Eigen::Vector3d(n(*rng), n(*rng), n(*rng)));
}

// Relative agreement of two information matrices through their inverses (the covariances).
double RelativeCovarianceError(const Eigen::MatrixXd& S, const Eigen::MatrixXd& R) {
  const Eigen::MatrixXd a = S.inverse(), b = R.inverse();
  return (a - b).norm() / b.norm();
}

struct PoseProblem {
  std::vector<std::array<double, 4>> q;
  std::vector<std::array<double, 3>> p;
  double qc[4], k[3] = {1.1, 0.9, 1.05};
  Problem problem;
  explicit PoseProblem(bool fix_k2) {
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 1.0);
    const int images = 6, points = 5;
    q.resize(images);
    p.resize(images);
    SetQuat(RandomRotation(&rng), qc);
    for (int i = 0; i < images; ++i) {
      SetQuat(RandomRotation(&rng), q[i].data());
      for (int a = 0; a < 3; ++a) p[i][a] = n(rng);
      problem.AddNuisance("pose_" + std::to_string(i) + ".rotation", q[i].data(), 4, ManifoldKind::kQuaternion);
      problem.AddNuisance("pose_" + std::to_string(i) + ".translation", p[i].data(), 3, ManifoldKind::kVector);
    }
    problem.AddCalibration("qc", qc, 4, ManifoldKind::kQuaternion, {"qc.rx", "qc.ry", "qc.rz"});
    ParamBlock& kb = problem.AddCalibration("k", k, 3, ManifoldKind::kVector, {"k.x", "k.y", "k.z"});
    if (fix_k2) problem.table().Fix(&kb, 2);
    for (int i = 0; i < images; ++i)
      for (int j = 0; j < points; ++j) {
        // Measurements off the model by noise, so that the residuals are not zero.
        auto* f =
            new PoseObservation{Eigen::Vector3d(n(rng), n(rng), n(rng)), Eigen::Vector3d(n(rng), n(rng), n(rng)), 0.1};
        problem.AddResidual(new ceres::AutoDiffCostFunction<PoseObservation, 3, 4, 3, 4, 3>(f),
                            {q[i].data(), p[i].data(), qc, k}, Family::kCorners, i);
      }
    for (int j = 0; j < 4; ++j) {
      auto* f =
          new DirectObservation{Eigen::Vector3d(n(rng), n(rng), n(rng)), Eigen::Vector3d(n(rng), n(rng), n(rng)), 0.3};
      problem.AddResidual(new ceres::AutoDiffCostFunction<DirectObservation, 3, 4>(f), {qc}, Family::kPrior);
    }
    problem.Finalize();
  }
};

TEST(Information, BlockDiagonalMatchesCeresCovariance) {
  PoseProblem pp(true);
  EXPECT_EQ(pp.problem.num_calibration(), 5);  // qc 3 + k 2 (k.z fixed)
  EXPECT_EQ(pp.problem.num_nuisance(), 36);
  InformationOptions o;
  o.elimination = Elimination::kBlockDiagonal;
  o.keep_blocks = true;
  const Information info = ComputeInformation(pp.problem, o);
  const Information ref = ComputeCeresInformation(pp.problem);
  EXPECT_LT(RelativeCovarianceError(info.S, ref.S), 1e-8);
  EXPECT_NEAR(info.chi2, ref.chi2, 1e-9 * ref.chi2);
  EXPECT_EQ(info.num_residuals, 6 * 5 * 3 + 4 * 3);
  EXPECT_EQ(info.rows_by_family.at(Family::kCorners), 90);
  EXPECT_NEAR(info.chi2_by_family.at(Family::kCorners) + info.chi2_by_family.at(Family::kPrior), info.chi2, 1e-9);
  ASSERT_EQ(info.h_nn_blocks.size(), 6u);
  EXPECT_EQ(info.h_cn.cols(), 36);
  EXPECT_EQ(pp.problem.table().CalibrationNames(), (std::vector<std::string>{"qc.rx", "qc.ry", "qc.rz", "k.x", "k.y"}));
}

TEST(Information, BandedEliminationEqualsBlockDiagonalOnPoses) {
  // The same block-diagonal H_nn through CHOLMOD (a band of 6 holds every 6x6 block) and through the LDLT of
  // each block: the two paths of one interface agree.
  PoseProblem pp(false);
  InformationOptions bd, band;
  bd.elimination = Elimination::kBlockDiagonal;
  band.elimination = Elimination::kBanded;
  band.band = 6;
  band.threads = 2;
  const Information a = ComputeInformation(pp.problem, bd), b = ComputeInformation(pp.problem, band);
  EXPECT_LT((a.S - b.S).norm(), 1e-9 * a.S.norm());
  EXPECT_NEAR(a.chi2, b.chi2, 1e-12 * a.chi2);
}

// A chain of K states x_k (nuisance) observed through the rotation qc, with steps x_k+1 - x_k - v (v calibration):
// the states' observations are Family::kRobotPose records, the steps Family::kImu.
struct Chain {
  std::vector<std::array<double, 3>> x;
  double qc[4], v[3] = {0.1, -0.2, 0.3};
  Problem problem;
  Chain(int K, uint32_t seed) : x(K) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    SetQuat(RandomRotation(&rng), qc);
    for (int k = 0; k < K; ++k) {
      for (int a = 0; a < 3; ++a) x[k][a] = n(rng);
      problem.AddNuisance("x" + std::to_string(k), x[k].data(), 3, ManifoldKind::kVector);
    }
    problem.AddCalibration("qc", qc, 4, ManifoldKind::kQuaternion, {"qc.rx", "qc.ry", "qc.rz"});
    problem.AddCalibration("v", v, 3, ManifoldKind::kVector, {"v.x", "v.y", "v.z"});
    for (int k = 0; k < K; ++k) {
      auto* f = new StateObservation{Eigen::Vector3d(n(rng), n(rng), n(rng)), 0.5};
      problem.AddResidual(new ceres::AutoDiffCostFunction<StateObservation, 3, 3, 4>(f), {x[k].data(), qc},
                          Family::kRobotPose, k);
      if (k + 1 < K)
        problem.AddResidual(new ceres::AutoDiffCostFunction<Step, 3, 3, 3, 3>(new Step{0.05}),
                            {x[k].data(), x[k + 1].data(), v}, Family::kImu, k);
    }
  }
};

// Banded elimination as the chain needs it: a state and its neighbour, 6 columns.
InformationOptions ChainBand() {
  InformationOptions o;
  o.elimination = Elimination::kBanded;
  o.band = 6;
  return o;
}

// Rows over different blocks in one record: rows 0-2 = (x_a - v) / sigma, rows 3-5 = (q_c * x_b - y) / sigma,
// rows 6-8 = (x_a + x_b + v) / sigma, with x_a and x_b two states apart (their columns not contiguous).
struct ThreeRuns {
  Eigen::Vector3d y;
  double sigma;
  template <typename T>
  bool operator()(const T* xa, const T* xb, const T* v, const T* qc, T* r) const {
    const Vec3<T> e = QuatFromArray(qc) * Vec3<T>(xb[0], xb[1], xb[2]);
    for (int a = 0; a < 3; ++a) {
      r[a] = (xa[a] - v[a]) / T(sigma);
      r[3 + a] = (e[a] - T(y[a])) / T(sigma);
      r[6 + a] = (xa[a] + xb[a] + v[a]) / T(sigma);
    }
    return true;
  }
};

// SpanRows (H_cn's storage): each row over its span, against the dense matrix it stands for; an empty row; the
// storage kept when the shape is the same.
TEST(SpanRows, EveryViewIsTheDenseMatrixs) {
  const std::vector<int> lo = {0, 3, 5, 0}, hi = {7, 6, 5, 2};  // row 2 empty
  SpanRows m;
  m.Shape(lo, hi, 7);
  ASSERT_EQ(m.size(), 7u + 3u + 0u + 2u);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(4, 7);
  for (int r = 0; r < 4; ++r)
    for (int c = lo[r]; c < hi[r]; ++c) D(r, c) = m.data()[m.index(r, c)] = 10 * r + c + 1;
  EXPECT_EQ(m.Dense(), D);
  EXPECT_EQ(m.DenseCols(2, 4), D.middleCols(2, 4));
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 7; ++c) EXPECT_EQ(m(r, c), D(r, c)) << r << " " << c;
  Eigen::MatrixXd T;
  m.DenseTransposeInto(&T);
  EXPECT_EQ(T, D.transpose());
  const Eigen::MatrixXd y = Eigen::MatrixXd::Random(7, 3);
  EXPECT_LT((m.Times(y) - D * y).cwiseAbs().maxCoeff(), 1e-12);
  const double* before = m.data();
  m.Shape(lo, hi, 7);
  EXPECT_EQ(m.data(), before);
  EXPECT_EQ(m.Dense(), D);  // the values kept with the storage
  m.SetZeroCols(1, 4);
  D.middleCols(1, 3).setZero();
  EXPECT_EQ(m.Dense(), D);
  SpanRows layout;
  layout.Shape(lo, hi, 7, false);
  EXPECT_EQ(layout.size(), 0u);
  for (int r = 0; r < 4; ++r)
    for (int c = lo[r]; c < hi[r]; ++c) EXPECT_EQ(layout.index(r, c), m.index(r, c));
}

// ComputeNormalEquations against J^T J and J^T r of the dense Jacobian of the records: the chain's records, whose
// rows share their blocks, ThreeRuns records, added run by run over their own blocks with their nuisance blocks
// apart, and a prior on a calibration block alone; H_cc whole, H_cn, the band, gc and gn to 1e-12 of their scale,
// on one to four threads (which share H_cn, the band and gn by stretches of the chain, the records across a cut
// added after them).
TEST(Information, NormalEquationsAreTheDenseJacobiansProducts) {
  Chain chain(20, 11);
  Problem& problem = chain.problem;
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k + 2 < 20; k += 3)
    problem.AddResidual(new ceres::AutoDiffCostFunction<ThreeRuns, 9, 3, 3, 3, 4>(
                            new ThreeRuns{Eigen::Vector3d(n(rng), n(rng), n(rng)), 0.2}),
                        {chain.x[k].data(), chain.x[k + 2].data(), chain.v, chain.qc}, Family::kCorners, k);
  problem.AddResidual(new VectorPrior(Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(0.01, 0.02, 0.5)), {chain.v},
                      Family::kGyroWalk, 0);
  // A calibration block local in time (as a bias knot): steps 6 to 9 only, H_cn's rows of it over states 6 to 9.
  double u[3] = {0.05, 0.02, -0.01};
  problem.AddCalibration("u", u, 3, ManifoldKind::kVector, {"u.x", "u.y", "u.z"});
  for (int k = 6; k < 9; ++k)
    problem.AddResidual(new ceres::AutoDiffCostFunction<Step, 3, 3, 3, 3>(new Step{0.07}),
                        {chain.x[k].data(), chain.x[k + 1].data(), u}, Family::kImu, k);
  problem.Finalize();
  InformationOptions o = ChainBand();
  o.band = 9;  // x_a to x_b: three states
  const int nc = problem.num_calibration(), nn = problem.num_nuisance(), np = nc + nn;
  Eigen::MatrixXd J(0, np);
  Eigen::VectorXd r(0);
  o.visit = [&](const RecordJacobian& rec) {
    Eigen::MatrixXd Jr = Eigen::MatrixXd::Zero(rec.res.size(), np);
    Jr.leftCols(nc) = rec.DenseJc(nc);
    for (const auto& [col, Jn] : rec.jn) Jr.middleCols(nc + col, Jn.cols()) = Jn;
    J.conservativeResize(J.rows() + Jr.rows(), np);
    J.bottomRows(Jr.rows()) = Jr;
    r.conservativeResize(r.size() + rec.res.size());
    r.tail(rec.res.size()) = rec.res;
  };
  ComputeInformation(problem, o);
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * r;
  const double scale = H.cwiseAbs().maxCoeff(), gscale = g.cwiseAbs().maxCoeff();
  o.visit = nullptr;
  for (int threads : {1, 2, 3, 4}) {
    o.threads = threads;
    NormalEquations eq;
    std::vector<NormalEquations> spare;
    ComputeNormalEquations(problem, o, &eq, &spare);
    EXPECT_LT((eq.Hcc - H.topLeftCorner(nc, nc)).cwiseAbs().maxCoeff(), 1e-12 * scale);
    EXPECT_LT((eq.Hcn.Dense() - H.topRightCorner(nc, nn)).cwiseAbs().maxCoeff(), 1e-12 * scale);
    // H_cn stored over each calibration column's span: u's from state 6 to 9, the others' the whole chain.
    const int cu = nc - 3;
    for (int c = 0; c < nc; ++c) {
      EXPECT_EQ(eq.Hcn.lo(c), c >= cu ? 18 : 0) << c;
      EXPECT_EQ(eq.Hcn.hi(c), c >= cu ? 30 : nn) << c;
    }
    EXPECT_EQ(eq.Hcn.size(), static_cast<size_t>((nc - 3) * nn + 3 * 12));
    EXPECT_LT((eq.gc - g.head(nc)).cwiseAbs().maxCoeff(), 1e-12 * gscale);
    EXPECT_LT((eq.gn - g.tail(nn)).cwiseAbs().maxCoeff(), 1e-12 * gscale);
    EXPECT_NEAR(eq.chi2, r.squaredNorm(), 1e-12 * r.squaredNorm());
    double worst = 0;
    for (int c = 0; c < nn; ++c)
      for (int off = 0; off < o.band; ++off) {
        const double ref = c + off < nn ? H(nc + c + off, nc + c) : 0.0;
        worst = std::max(worst, std::abs(eq.band[static_cast<size_t>(c) * o.band + off] - ref));
      }
    EXPECT_LT(worst, 1e-12 * scale) << threads << " threads";
    // Entries beyond the band are zero in the dense product: the band holds all of H_nn.
    for (int c = 0; c < nn; ++c)
      for (int rr = c + o.band; rr < nn; ++rr) ASSERT_EQ(H(nc + rr, nc + c), 0.0);
  }
}

TEST(Information, BandedChainMatchesCeresCovariance) {
  Chain chain(40, 3);
  Problem& problem = chain.problem;
  problem.Finalize();
  InformationOptions o = ChainBand();
  o.threads = 2;
  const Information info = ComputeInformation(problem, o);
  const Information ref = ComputeCeresInformation(problem);
  EXPECT_LT(RelativeCovarianceError(info.S, ref.S), 1e-8);
  // A band too narrow for the chain is an error, not a silent truncation.
  o.band = 3;
  EXPECT_THROW(ComputeInformation(problem, o), SolveError);
}

// Calibration blocks that meet only a later stretch of the chain, added in the opposite order of where they start
// (w1 from state 25 on, then w2 from state 10 on): the Schur complement takes the calibration columns in the order of
// their first nuisance row and leaves out the zeros above it, and gives them back in their own order (against
// Ceres's covariance, and against the dense elimination of the whole H).
TEST(Information, CalibrationColumnsStartingLateMatchCeresCovariance) {
  Chain chain(40, 4);
  Problem& problem = chain.problem;
  double w1[3] = {0.2, 0.1, -0.1}, w2[3] = {-0.3, 0.2, 0.05};
  problem.AddCalibration("w1", w1, 3, ManifoldKind::kVector, {"w1.x", "w1.y", "w1.z"});
  problem.AddCalibration("w2", w2, 3, ManifoldKind::kVector, {"w2.x", "w2.y", "w2.z"});
  for (int k = 10; k + 1 < 40; ++k)
    problem.AddResidual(new ceres::AutoDiffCostFunction<Step, 3, 3, 3, 3>(new Step{0.2}),
                        {chain.x[k].data(), chain.x[k + 1].data(), k >= 25 ? w1 : w2}, Family::kImu, k);
  problem.Finalize();
  InformationOptions o = ChainBand();
  o.threads = 2;
  o.keep_blocks = true;
  const Information info = ComputeInformation(problem, o);
  const Information ref = ComputeCeresInformation(problem);
  EXPECT_LT(RelativeCovarianceError(info.S, ref.S), 1e-8);
  // The dense elimination: S = H_cc - H_cn H_nn^-1 H_nc from the band and H_cn the information kept.
  const int nc = problem.num_calibration(), nn = problem.num_nuisance();
  NormalEquations eq;
  std::vector<NormalEquations> spare;
  ComputeNormalEquations(problem, o, &eq, &spare);
  Eigen::MatrixXd Hnn = Eigen::MatrixXd::Zero(nn, nn);
  for (int c = 0; c < nn; ++c)
    for (int off = 0; off < o.band && c + off < nn; ++off)
      Hnn(c + off, c) = Hnn(c, c + off) = eq.band[static_cast<size_t>(c) * o.band + off];
  const Eigen::MatrixXd Hcc = eq.Hcc.selfadjointView<Eigen::Lower>();
  const Eigen::MatrixXd Hcn = eq.Hcn.Dense();
  const Eigen::MatrixXd S = Hcc - Hcn * Hnn.llt().solve(Hcn.transpose());
  EXPECT_LT((info.S - S).cwiseAbs().maxCoeff(), 1e-9 * S.cwiseAbs().maxCoeff());
  ASSERT_EQ(nc, 12);
}

// The factorisation choice (lm.h's kAuto, redundancy_factor kAuto): calibration blocks that span the chain keep the
// banded arrow; thirty more, each meeting two states only, make the whole matrix far cheaper.
TEST(Information, WholeFactorIsCheaperWithManyCalibrationColumnsLocalInTime) {
  Chain global(60, 6);
  global.problem.Finalize();
  EXPECT_FALSE(WholeFactorIsCheaper(global.problem, ChainBand().band));
  Chain local(60, 6);
  std::vector<std::array<double, 3>> w(30, {0.1, 0.0, -0.1});
  for (int k = 0; k < 30; ++k) {
    local.problem.AddCalibration("w" + std::to_string(k), w[k].data(), 3, ManifoldKind::kVector,
                                 {"w.x", "w.y", "w.z"});
    local.problem.AddResidual(new ceres::AutoDiffCostFunction<Step, 3, 3, 3, 3>(new Step{0.2}),
                              {local.x[2 * k].data(), local.x[2 * k + 1].data(), w[k].data()}, Family::kImu, 2 * k);
  }
  local.problem.Finalize();
  EXPECT_TRUE(WholeFactorIsCheaper(local.problem, ChainBand().band));
}

// Helmert's redundancies (ComputeGroupRedundancy) against the dense computation on the banded chain: rows of the
// state observations (group 0), of the steps (group 1) and a prior on v alone (group 2, calibration blocks only:
// exact). share_g = tr(H^-1 J_g^T J_g), and the shares of all rows sum to the number of parameters.
TEST(Information, GroupRedundancyMatchesTheDenseTraces) {
  Chain chain(30, 5);
  Problem& problem = chain.problem;
  double* v = chain.v;
  problem.AddResidual(new VectorPrior(Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(0.01, 0.02, 0.5)), {v},
                      Family::kGyroWalk, 0);
  problem.Finalize();
  const auto group = [](const ResidualRecord& rec, int) {
    const Family f = rec.family;
    return f == Family::kRobotPose ? 0 : f == Family::kImu ? 1 : f == Family::kGyroWalk ? 2 : -1;
  };
  // Dense J (rows x [calibration, nuisance]) from the records.
  InformationOptions o = ChainBand();
  const int nc = problem.num_calibration(), nn = problem.num_nuisance(), np = nc + nn;
  std::vector<Eigen::MatrixXd> Jg(3, Eigen::MatrixXd(0, np));
  o.visit = [&](const RecordJacobian& r) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(r.res.size(), np);
    J.leftCols(nc) = r.DenseJc(nc);
    for (const auto& [col, Jn] : r.jn) J.middleCols(nc + col, Jn.cols()) = Jn;
    const int g = group(problem.records()[r.record], 0);
    Eigen::MatrixXd& A = Jg[g];
    A.conservativeResize(A.rows() + J.rows(), np);
    A.bottomRows(J.rows()) = J;
  };
  ComputeInformation(problem, o);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(np, np);
  for (const auto& J : Jg) H += J.transpose() * J;
  const Eigen::MatrixXd Hinv = H.inverse();
  double total = 0;
  o.visit = nullptr;
  const GroupRedundancy gr = ComputeGroupRedundancy(problem, o, group, 3, 4000);
  for (int g = 0; g < 3; ++g) {
    const double exact = (Hinv * Jg[g].transpose() * Jg[g]).trace();
    total += exact;
    EXPECT_EQ(gr.rows[g], Jg[g].rows());
    // The prior alone is exact; the others within Hutchinson's error (4000 probes).
    EXPECT_NEAR(gr.share[g], exact, g == 2 ? 1e-9 : 0.03 * exact + 0.1) << "group " << g;
  }
  EXPECT_NEAR(total, np, 1e-8 * np);
  EXPECT_NEAR(gr.exact[2], gr.share[2], 0.0);
  EXPECT_GT(gr.share[2], 0.5);  // the prior on v.x matters against the steps' information
  // The shares sum to the parameters, the redundancies to rows - parameters.
  EXPECT_NEAR(gr.share[0] + gr.share[1] + gr.share[2], np, 0.03 * np);
  // H factored whole and by blocks through the Schur complement: the same figures to rounding, the same probes
  // (the chain's few calibration columns take the blocks by default).
  InformationOptions ow = o, ob = o;
  ow.redundancy_factor = InformationOptions::Factor::kWhole;
  ob.redundancy_factor = InformationOptions::Factor::kBlocks;
  const GroupRedundancy gw = ComputeGroupRedundancy(problem, ow, group, 3, 4000);
  const GroupRedundancy gb = ComputeGroupRedundancy(problem, ob, group, 3, 4000);
  EXPECT_TRUE(gw.whole_factor);
  EXPECT_FALSE(gb.whole_factor);
  EXPECT_FALSE(gr.whole_factor);
  for (int g = 0; g < 3; ++g) {
    EXPECT_NEAR(gw.share[g], gr.share[g], 1e-9 * std::abs(gr.share[g])) << "group " << g;
    EXPECT_NEAR(gw.exact[g], gr.exact[g], 1e-9 * std::abs(gr.exact[g]) + 1e-15) << "group " << g;
  }
  for (int g = 0; g < 3; ++g) {
    EXPECT_NEAR(gb.share[g], gr.share[g], 1e-9 * std::abs(gr.share[g])) << "group " << g;
    EXPECT_NEAR(gb.exact[g], gr.exact[g], 1e-9 * std::abs(gr.exact[g]) + 1e-15) << "group " << g;
    EXPECT_EQ(gb.ss[g], gr.ss[g]);
  }
}

// The binned reduced scores (ComputeBinnedScores) against the dense computation on the banded chain: per row
// g_j = J_c,j^T r_j - H_cn H_nn^-1 J_n,j^T r_j, summed per group (state observations 0, steps 1) and bin (records
// k / 6), and squared per group (the row meat, also over a few columns only); at the least-squares solution the sum
// of all scores vanishes.
TEST(Information, BinnedScoresMatchTheDenseReducedGradientAndSumToZeroAtTheSolution) {
  Chain chain(30, 7);
  Problem& problem = chain.problem;
  problem.Finalize();
  InformationOptions o = ChainBand();
  const int nc = problem.num_calibration(), nn = problem.num_nuisance(), np = nc + nn, nb = 5;
  const auto bin = [](const ResidualRecord& r) { return r.index / 6; };
  const auto group = [](const ResidualRecord& rec, int) { return rec.family == Family::kRobotPose ? 0 : 1; };
  struct Row {
    Eigen::VectorXd j;
    double r;
    int g, b;
  };
  std::vector<Row> rows;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(np, np);
  o.visit = [&](const RecordJacobian& rec) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rec.res.size(), np);
    J.leftCols(nc) = rec.DenseJc(nc);
    for (const auto& [col, Jn] : rec.jn) J.middleCols(nc + col, Jn.cols()) = Jn;
    H += J.transpose() * J;
    const ResidualRecord& rr = problem.records()[rec.record];
    for (int i = 0; i < J.rows(); ++i) rows.push_back({J.row(i).transpose(), rec.res[i], group(rr, i), bin(rr)});
  };
  ComputeInformation(problem, o);
  o.visit = nullptr;
  const Eigen::MatrixXd Hcn = H.topRightCorner(nc, nn), Hnn = H.bottomRightCorner(nn, nn);
  const Eigen::MatrixXd R = Hcn * Hnn.inverse();
  std::vector<Eigen::MatrixXd> G(2, Eigen::MatrixXd::Zero(nc, nb));
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(nc, 2);
  for (const Row& w : rows) {
    const Eigen::VectorXd g = w.j.head(nc) * w.r - R * (w.j.tail(nn) * w.r);
    G[w.g].col(w.b) += g;
    meat.col(w.g) += g.cwiseAbs2();
  }
  const BinnedScores bs = ComputeBinnedScores(problem, o, bin, nb, group, 2);
  ASSERT_EQ(bs.G.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT((bs.G[k] - G[k]).norm(), 1e-9 * G[k].norm()) << k;
    EXPECT_LT((bs.row_meat.col(k) - meat.col(k)).norm(), 1e-9 * meat.col(k).norm()) << k;
    long n = 0;
    for (long c : bs.rows[k]) n += c;
    EXPECT_EQ(n, k == 0 ? 3 * 30 : 3 * 29);
  }
  // The row meat over some columns only (the others zero), or none; the binned scores the same.
  const std::vector<int> some = {1, 4}, none;
  const BinnedScores part = ComputeBinnedScores(problem, o, bin, nb, group, 2, &some);
  const BinnedScores only_g = ComputeBinnedScores(problem, o, bin, nb, group, 2, &none);
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT((part.G[k] - G[k]).norm(), 1e-9 * G[k].norm()) << k;
    EXPECT_LT((only_g.G[k] - G[k]).norm(), 1e-9 * G[k].norm()) << k;
    EXPECT_TRUE(only_g.row_meat.isZero(0.0));
    for (int c = 0; c < nc; ++c) {
      if (c == 1 || c == 4)
        EXPECT_NEAR(part.row_meat(c, k), meat(c, k), 1e-9 * meat.col(k).norm()) << c;
      else
        EXPECT_EQ(part.row_meat(c, k), 0.0) << c;
    }
  }
  const std::vector<int> beyond = {nc};
  EXPECT_THROW(ComputeBinnedScores(problem, o, bin, nb, group, 2, &beyond), SolveError);
  EXPECT_GT((G[0] + G[1]).norm(), 1e-3);  // away from the solution the scores do not sum to zero
  // At the solution: all scores sum to zero (each bin's alone does not).
  ceres::Solver::Options so;
  so.function_tolerance = so.gradient_tolerance = so.parameter_tolerance = 1e-15;
  so.max_num_iterations = 100;
  ceres::Solver::Summary sum;
  ceres::Solve(so, &problem.ceres(), &sum);
  const BinnedScores at = ComputeBinnedScores(problem, o, bin, nb, group, 2);
  const Eigen::MatrixXd total = at.G[0] + at.G[1];
  EXPECT_LT(total.rowwise().sum().norm(), 1e-6 * total.norm());  // 3e-8 relative here
  EXPECT_GT(total.col(0).norm(), 1e-3);
}

// The passes after a solve share one accumulation of H while the values stay (the problem's information cache): a
// changed value is seen at once (the result equals ceres::Covariance's at the new
// values), and the threaded passes give what one thread gives.
TEST(Information, CachedInformationFollowsTheValuesAndThreadsAgree) {
  Chain chain(30, 11);
  Problem& problem = chain.problem;
  problem.Finalize();
  InformationOptions o = ChainBand();
  const Information a = ComputeInformation(problem, o);
  const Information a2 = ComputeInformation(problem, o);  // from the cache: the same figures
  EXPECT_EQ((a.S - a2.S).norm(), 0.0);
  chain.qc[0] += 0.3;  // a rotation moved (un-normalised on purpose: the residual normalises it)
  const Information b = ComputeInformation(problem, o);
  EXPECT_GT((a.S - b.S).norm(), 1e-3 * a.S.norm());
  EXPECT_LT(RelativeCovarianceError(b.S, ComputeCeresInformation(problem).S), 1e-8);
  // A nuisance value moved (the rotation's Jacobian depends on the state it rotates).
  chain.x[4][1] += 2.0;
  const Information c = ComputeInformation(problem, o);
  EXPECT_GT((c.S - b.S).norm(), 1e-6 * b.S.norm());
  EXPECT_LT(RelativeCovarianceError(c.S, ComputeCeresInformation(problem).S), 1e-8);
  // Threads: the group redundancies and the binned scores of 1 and 2 threads agree.
  const auto group = [](const ResidualRecord& rec, int) { return rec.family == Family::kRobotPose ? 0 : 1; };
  const auto bin = [](const ResidualRecord& r) { return r.index / 6; };
  InformationOptions o2 = o;
  o2.threads = 2;
  const GroupRedundancy r1 = ComputeGroupRedundancy(problem, o, group, 2, 16);
  const GroupRedundancy r2 = ComputeGroupRedundancy(problem, o2, group, 2, 16);
  const BinnedScores s1 = ComputeBinnedScores(problem, o, bin, 5, group, 2);
  const BinnedScores s2 = ComputeBinnedScores(problem, o2, bin, 5, group, 2);
  for (int g = 0; g < 2; ++g) {
    EXPECT_EQ(r1.rows[g], r2.rows[g]);
    EXPECT_NEAR(r1.ss[g], r2.ss[g], 1e-12 * r1.ss[g]);
    EXPECT_NEAR(r1.share[g], r2.share[g], 1e-10 * r1.share[g]);
    EXPECT_EQ(r1.abs_rows[g].size(), r2.abs_rows[g].size());
    EXPECT_NEAR(r1.TrimmedFactor(g, 4.0), r2.TrimmedFactor(g, 4.0), 1e-12);
    EXPECT_LT((s1.G[g] - s2.G[g]).norm(), 1e-12 * s1.G[g].norm());
    EXPECT_LT((s1.row_meat.col(g) - s2.row_meat.col(g)).norm(), 1e-12 * s1.row_meat.col(g).norm());
    EXPECT_EQ(s1.rows[g], s2.rows[g]);
  }
}

TEST(Information, TangentJacobianOfQuaternionIsTheLeftPerturbation) {
  // d/dphi of f(Exp(phi) q) at 0 from the ambient Jacobian equals central differences.
  const Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(0.3, -0.2, 0.5));
  double x[4];
  SetQuat(q, x);
  const Eigen::Vector3d X(0.4, 1.0, -0.7);
  ceres::AutoDiffCostFunction<Rot, 3, 4> cf(new Rot{X});
  double r[3], ja[12];
  const double* params[1] = {x};
  double* jacs[1] = {ja};
  ASSERT_TRUE(cf.Evaluate(params, r, jacs));
  const Eigen::MatrixXd Jt = TangentJacobian(x, ja, 3, 4, ManifoldKind::kQuaternion, {0, 1, 2});
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = 1e-6;
    const Eigen::Vector3d fp = ExpQ(d) * q * X, fm = ExpQ(Eigen::Vector3d(-d)) * q * X;
    EXPECT_LT((Jt.col(k) - (fp - fm) / 2e-6).norm(), 1e-8);
  }
  // Selected columns.
  const Eigen::MatrixXd J2 = TangentJacobian(x, ja, 3, 4, ManifoldKind::kQuaternion, {0, 2});
  EXPECT_LT((J2.col(1) - Jt.col(2)).norm(), 1e-15);
}

}  // namespace
}  // namespace rigcal
