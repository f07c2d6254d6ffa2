// rigcal's Levenberg-Marquardt (problem/lm.h) against Ceres's on the same problem: a track of poses (nuisance: a
// quaternion and a position per knot, banded) seen through calibration blocks (a quaternion, a vector, a vector with
// a fixed entry), nonlinear enough to take several iterations. Both factorisations (the banded arrow and CHOLMOD on
// the whole matrix) must reach Ceres's solution in Ceres's number of iterations; the stopping rules and the
// refusals of a problem the solver cannot see whole.
#include "rigcal/problem/lm.h"

#include "rigcal/problem/convergence.h"
#include "rigcal/problem/normal_equations.h"
#include "whole_matrix.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "problem_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/residuals/manifolds.h"

namespace rigcal {
namespace {

using problem_test::DirectObservation;
using problem_test::SetQuat;

// A point X seen from knot k: r = (q_k * (qc * X + t) + x_k - y) / sigma.
struct Seen {
  Eigen::Vector3d X, y;
  double sigma;
  template <typename T>
  bool operator()(const T* qk, const T* xk, const T* qc, const T* t, T* r) const {
    const Vec3<T> c = QuatFromArray(qc) * X.cast<T>() + Vec3<T>(t[0], t[1], t[2]);
    const Vec3<T> e = QuatFromArray(qk) * c + Vec3<T>(xk[0], xk[1], xk[2]);
    for (int a = 0; a < 3; ++a) r[a] = (e[a] - T(y[a])) / T(sigma);
    return true;
  }
};

// Smoothness between knots k and k + 1: the rotation's vector part and the position's change, with scales.
struct Smooth {
  double sr, sp;
  template <typename T>
  bool operator()(const T* q0, const T* x0, const T* q1, const T* x1, T* r) const {
    const Eigen::Quaternion<T> d = QuatFromArray(q0).conjugate() * QuatFromArray(q1);
    for (int a = 0; a < 3; ++a) r[a] = T(2) * d.vec()[a] / T(sr);
    for (int a = 0; a < 3; ++a) r[3 + a] = (x1[a] - x0[a]) / T(sp);
    return true;
  }
};

// A range with a scale and an offset: r = (s0 |x_k| + s1 - d) / sigma (s1 fixed in the tests).
struct Range {
  double d, sigma;
  template <typename T>
  bool operator()(const T* xk, const T* s, T* r) const {
    r[0] = (s[0] * Vec3<T>(xk[0], xk[1], xk[2]).norm() + s[1] - T(d)) / T(sigma);
    return true;
  }
};

// The track, its measurements simulated from a truth and its blocks started away from it (the same for a seed).
struct Track {
  std::vector<std::array<double, 4>> q;
  std::vector<std::array<double, 3>> x;
  double qc[4], t[3], s[2];
  Problem problem;

  // before_finalize: more residuals on the track's blocks before the problem is finalised.
  Track(int K, uint32_t seed, const std::function<void(Track*)>& before_finalize = nullptr) : q(K), x(K) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    const auto rvec = [&](double sd) { return Eigen::Vector3d(sd * n(rng), sd * n(rng), sd * n(rng)); };
    // Truth.
    std::vector<Eigen::Quaterniond> Q(K);
    std::vector<Eigen::Vector3d> P(K);
    for (int k = 0; k < K; ++k) {
      Q[k] = ExpQ(Eigen::Vector3d(0.3 * std::sin(0.2 * k), 0.2 * std::cos(0.15 * k), 0.05 * k));
      P[k] = Eigen::Vector3d(2 + std::cos(0.1 * k), std::sin(0.1 * k), 0.5 + 0.02 * k);
    }
    const Eigen::Quaterniond QC = ExpQ(Eigen::Vector3d(0.2, -0.4, 0.3));
    const Eigen::Vector3d T(0.1, -0.2, 0.05);
    const double S0 = 1.02, S1 = 0.0;
    // Start: 0.1 rad and 0.1 m off on the knots, 0.3 rad and 0.2 m on the calibration, the scale 5 % off.
    for (int k = 0; k < K; ++k) {
      SetQuat(ExpQ(rvec(0.1)) * Q[k], q[k].data());
      const Eigen::Vector3d p = P[k] + rvec(0.1);
      for (int a = 0; a < 3; ++a) x[k][a] = p[a];
      problem.AddNuisance("q" + std::to_string(k), q[k].data(), 4, ManifoldKind::kQuaternion);
      problem.AddNuisance("x" + std::to_string(k), x[k].data(), 3, ManifoldKind::kVector);
    }
    SetQuat(ExpQ(Eigen::Vector3d(0.3, 0, 0)) * QC, qc);
    for (int a = 0; a < 3; ++a) t[a] = T[a] + 0.2;
    s[0] = 1.0, s[1] = S1;
    problem.AddCalibration("qc", qc, 4, ManifoldKind::kQuaternion, {"qc.rx", "qc.ry", "qc.rz"});
    problem.AddCalibration("t", t, 3, ManifoldKind::kVector, {"t.x", "t.y", "t.z"});
    ParamBlock& sb = problem.AddCalibration("s", s, 2, ManifoldKind::kVector, {"s.0", "s.1"});
    problem.table().Fix(&sb, 1);
    for (int k = 0; k < K; ++k) {
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d X = rvec(1.0);
        const Eigen::Vector3d y = Q[k] * (QC * X + T) + P[k] + rvec(0.01);
        problem.AddResidual(new ceres::AutoDiffCostFunction<Seen, 3, 4, 3, 4, 3>(new Seen{X, y, 0.01}),
                            {q[k].data(), x[k].data(), qc, t}, Family::kCorners, k);
      }
      problem.AddResidual(new ceres::AutoDiffCostFunction<Range, 1, 3, 2>(new Range{S0 * P[k].norm() + S1 +
                                                                                      0.01 * n(rng), 0.01}),
                          {x[k].data(), s}, Family::kRobotPose, k);
      if (k + 1 < K)
        problem.AddResidual(new ceres::AutoDiffCostFunction<Smooth, 6, 4, 3, 4, 3>(new Smooth{0.2, 0.3}),
                            {q[k].data(), x[k].data(), q[k + 1].data(), x[k + 1].data()}, Family::kImu, k);
    }
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d Z = rvec(1.0);
      problem.AddResidual(new ceres::AutoDiffCostFunction<DirectObservation, 3, 4>(
                              new DirectObservation{Z, QC * Z + rvec(0.001), 0.001}),
                          {qc}, Family::kPrior);
    }
    if (before_finalize) before_finalize(this);
    problem.Finalize();
  }

  std::vector<double> Values() const {
    std::vector<double> v(qc, qc + 4);
    v.insert(v.end(), t, t + 3);
    v.insert(v.end(), s, s + 2);
    for (size_t k = 0; k < q.size(); ++k) {
      v.insert(v.end(), q[k].begin(), q[k].end());
      v.insert(v.end(), x[k].begin(), x[k].end());
    }
    return v;
  }
};

ceres::Solver::Options Options() {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 2;
  so.logging_type = ceres::SILENT;
  return so;
}

InformationOptions Band() {
  InformationOptions io;
  io.elimination = Elimination::kBanded;
  io.band = 12;  // a smoothness residual: two knots of 6 columns
  io.threads = 2;
  return io;
}

TEST(BandedLm, ReachesCeresSolutionInCeresIterationsWithBothFactorisations) {
  Track ref(60, 4);
  ceres::Solver::Summary rs;
  ceres::Solve(Options(), &ref.problem.ceres(), &rs);
  ASSERT_EQ(rs.termination_type, ceres::CONVERGENCE) << rs.message;
  const std::vector<double> want = ref.Values();
  for (LmLinear linear : {LmLinear::kBandedArrow, LmLinear::kWhole}) {
    Track tr(60, 4);
    ceres::Solver::Summary sum;
    SolveBandedLm(Options(), Band(), &tr.problem, &sum, linear);
    SCOPED_TRACE(linear == LmLinear::kBandedArrow ? "banded arrow" : "whole");
    EXPECT_EQ(sum.termination_type, ceres::CONVERGENCE) << sum.message;
    EXPECT_NEAR(sum.initial_cost, rs.initial_cost, 1e-9 * rs.initial_cost);
    EXPECT_NEAR(sum.final_cost, rs.final_cost, 1e-10 * rs.final_cost);
    EXPECT_GT(sum.initial_cost, 1e3 * sum.final_cost);  // a real solve: the start is far
    EXPECT_EQ(sum.iterations.size(), rs.iterations.size());
    EXPECT_GE(sum.iterations.size(), 5u);
    const std::vector<double> got = tr.Values();
    ASSERT_EQ(got.size(), want.size());
    double worst = 0;
    for (size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(got[i] - want[i]));
    EXPECT_LT(worst, 1e-8);
    EXPECT_EQ(tr.s[1], 0.0);  // the fixed entry stays
    // Every iteration's cost as Ceres's (the same steps), to the rounding of the two J^T J.
    for (size_t i = 0; i < std::min(sum.iterations.size(), rs.iterations.size()); ++i) {
      EXPECT_NEAR(sum.iterations[i].cost, rs.iterations[i].cost, 1e-8 * rs.iterations[i].cost) << "iteration " << i;
      EXPECT_EQ(sum.iterations[i].step_is_successful, rs.iterations[i].step_is_successful) << "iteration " << i;
    }
    // The normal equations at the solution are left in the cache for the information.
    NormalEquations eq;
    EXPECT_TRUE(TakeCachedNormalEquations(tr.problem, Band(), &eq));
    EXPECT_NEAR(0.5 * eq.chi2, sum.final_cost, 1e-12 * sum.final_cost);
  }
}

// A solve stopped on function_tolerance names the relative cost change of the trial step it did not take
// (StoppingRelativeChange, read from the message), and it is the change the next iteration makes when the solve goes
// on: Ceres's and rigcal's Levenberg-Marquardt alike. Other stops give -1.
TEST(BandedLm, TheStoppingTrialStepsChangeIsTheNextIterations) {
  for (bool ours : {false, true}) {
    SCOPED_TRACE(ours ? "banded" : "ceres");
    const auto solve = [&](ceres::Solver::Options so, ceres::Solver::Summary* sum) {
      Track tr(60, 4);
      if (ours)
        SolveBandedLm(so, Band(), &tr.problem, sum, LmLinear::kWhole);
      else
        ceres::Solve(so, &tr.problem.ceres(), sum);
    };
    ceres::Solver::Options loose = Options();
    loose.function_tolerance = 1e-3;
    ceres::Solver::Summary a;
    solve(loose, &a);
    ASSERT_EQ(a.termination_type, ceres::CONVERGENCE) << a.message;
    const double stop = StoppingRelativeChange(a);
    EXPECT_GT(stop, 0.0) << a.message;
    EXPECT_LE(stop, 1e-3) << a.message;
    // Going on: the same steps, then the one the loose solve stopped at.
    ceres::Solver::Options on = Options();
    on.function_tolerance = 1e-15;
    on.max_num_iterations = static_cast<int>(a.iterations.size());
    ceres::Solver::Summary b;
    solve(on, &b);
    ASSERT_GT(b.iterations.size(), a.iterations.size());
    const ceres::IterationSummary& next = b.iterations[a.iterations.size()];
    ASSERT_TRUE(next.step_is_successful);
    const double before = next.cost + next.cost_change;
    EXPECT_NEAR(stop, std::abs(next.cost_change) / before, 1e-5 * stop);
    EXPECT_EQ(StoppingRelativeChange(b), -1.0) << b.message;  // the iteration limit
  }
  ceres::Solver::Summary other;
  other.termination_type = ceres::CONVERGENCE;
  other.message = "Parameter tolerance reached. Relative step_norm: 1e-13 <= 1e-12.";
  EXPECT_EQ(StoppingRelativeChange(other), -1.0);
  other.message = "Function tolerance reached. |cost_change|/cost: 2.5e-07 <= 1.000000e-06";
  EXPECT_DOUBLE_EQ(StoppingRelativeChange(other), 2.5e-7);
  other.termination_type = ceres::NO_CONVERGENCE;
  EXPECT_EQ(StoppingRelativeChange(other), -1.0);
}

// A kept factorisation stands for H only when it was of H + diag(d) with d within the relative damping asked for
// (FactorsNear, the redundancies' reuse of a solve's last step): a larger damping, another H, a failed
// factorisation or none are refused.
TEST(WholeFactor, StandsForHOnlyWithinItsDamping) {
  Track tr(60, 4);
  NormalEquations eq;
  std::vector<NormalEquations> spare;
  ComputeNormalEquations(tr.problem, Band(), &eq, &spare);
  const int nc = tr.problem.num_calibration(), nn = tr.problem.num_nuisance(), width = Band().band;
  Eigen::VectorXd diag(nc + nn);
  for (int i = 0; i < nc; ++i) diag[i] = eq.Hcc(i, i);
  for (int c = 0; c < nn; ++c) diag[nc + c] = eq.band[static_cast<size_t>(c) * width];
  WholeFactor f;
  f.matrix = std::make_unique<WholeMatrix>(tr.problem, width);
  EXPECT_FALSE(f.FactorsNear(eq, 1e-8));  // nothing factored yet
  ASSERT_TRUE(f.Factorize(eq, 1e-9 * diag));
  EXPECT_TRUE(f.FactorsNear(eq, 1e-8));
  EXPECT_FALSE(f.FactorsNear(eq, 1e-10));
  NormalEquations other = eq;
  other.band[1] *= 1.0 + 1e-12;  // an entry off the diagonal
  EXPECT_FALSE(f.FactorsNear(other, 1e-8));
  ASSERT_TRUE(f.Factorize(eq, 1e-7 * diag));
  EXPECT_FALSE(f.FactorsNear(eq, 1e-8));
  ASSERT_TRUE(f.Factorize(eq, Eigen::VectorXd::Zero(nc + nn)));
  EXPECT_TRUE(f.FactorsNear(eq, 1e-8));
  NormalEquations bad = eq;
  bad.band[0] = -1.0;  // not positive definite
  EXPECT_FALSE(f.Factorize(bad, Eigen::VectorXd::Zero(nc + nn)));
  EXPECT_FALSE(f.FactorsNear(bad, 1e-8));
}

// r = (b - x_k[a]) / sigma: a calibration block local in time (a bias knot's pattern), on one knot's position.
struct Local {
  int a;
  double sigma;
  template <typename T>
  bool operator()(const T* b, const T* xk, T* r) const {
    r[0] = (b[0] - xk[a]) / T(sigma);
    return true;
  }
};

// r = (b0 - b1) / sigma: two local blocks that share a record (a bias walk's prior between knots).
struct Pair {
  double sigma;
  template <typename T>
  bool operator()(const T* b0, const T* b1, T* r) const {
    r[0] = (b0[0] - b1[0]) / T(sigma);
    return true;
  }
};

// H + diag(d) as a dense matrix from the normal equations (the original column order).
Eigen::MatrixXd DenseH(const NormalEquations& eq, int nc, int nn, int width, const Eigen::VectorXd& d) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nc + nn, nc + nn);
  H.topLeftCorner(nc, nc) = eq.Hcc.selfadjointView<Eigen::Lower>();
  const Eigen::MatrixXd hcn = eq.Hcn.Dense();
  H.topRightCorner(nc, nn) = hcn;
  H.bottomLeftCorner(nn, nc) = hcn.transpose();
  for (int c = 0; c < nn; ++c)
    for (int off = 0; off < width && c + off < nn; ++off)
      H(nc + c + off, nc + c) = H(nc + c, nc + c + off) = eq.band[static_cast<size_t>(c) * width + off];
  H.diagonal() += d;
  return H;
}

// From WholeMatrix::kTwoWayMinColumns nuisance columns on, the whole matrix is factored as two halves and a
// separator (the halves on two threads): on a track of 400 knots (2,400 nuisance columns) with global calibration
// blocks and local ones (one in each half, one across the cut, and a pair of the two halves that share a record, which
// both go to the separator), its solves are those of the dense H + D to 1e-10, the same to the bit on one thread as on
// two, and a matrix that is not positive definite is refused.
TEST(WholeFactor, TwoHalvesAndASeparatorSolveAsTheDenseMatrix) {
  constexpr int K = 400;
  double b[5] = {0.1, -0.2, 0.3, 0.05, -0.1};
  const auto locals = [&](Track* t) {
    const int at[5][2] = {{20, 60}, {300, 340}, {190, 215}, {150, 180}, {230, 260}};  // knot ranges
    for (int j = 0; j < 5; ++j) {
      t->problem.AddCalibration("b" + std::to_string(j), b + j, 1, ManifoldKind::kVector, {"b" + std::to_string(j)});
      for (int k = at[j][0]; k < at[j][1]; ++k)
        t->problem.AddResidual(new ceres::AutoDiffCostFunction<Local, 1, 1, 3>(new Local{k % 3, 0.05}),
                               {b + j, t->x[k].data()}, Family::kPrior);
    }
    t->problem.AddResidual(new ceres::AutoDiffCostFunction<Pair, 1, 1, 1>(new Pair{0.1}), {b + 3, b + 4},
                           Family::kPrior);
  };
  Track tr(K, 9, locals);
  NormalEquations eq;
  std::vector<NormalEquations> spare;
  ComputeNormalEquations(tr.problem, Band(), &eq, &spare);
  const int nc = tr.problem.num_calibration(), nn = tr.problem.num_nuisance(), width = Band().band;
  ASSERT_GE(nn, WholeMatrix::kTwoWayMinColumns);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(nc + nn);
  for (int i = 0; i < nc + nn; i += 7) d[i] = 1e-3 * (1 + i % 5);
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd rhs(nc + nn, 3);
  for (int i = 0; i < rhs.size(); ++i) rhs.data()[i] = g(rng);
  const Eigen::MatrixXd H = DenseH(eq, nc, nn, width, d);
  const Eigen::MatrixXd expected = H.ldlt().solve(rhs);
  Eigen::MatrixXd x[2];
  for (int threads : {1, 2}) {
    WholeFactor f;
    f.threads = threads;
    f.matrix = std::make_unique<WholeMatrix>(tr.problem, width);
    const auto [n1, n2] = f.matrix->halves();
    EXPECT_GT(n1, nn / 3);
    EXPECT_GT(n2, nn / 3);
    EXPECT_LT(n1 + n2, nc + nn - width);  // the separator: the cut's band columns, the global and crossing blocks
    ASSERT_TRUE(f.Factorize(eq, d));
    EXPECT_TRUE(f.two_way != nullptr) << "factored as one matrix: a half's column had an entry outside it";
    ASSERT_TRUE(f.Solve(rhs, &x[threads - 1]));
    EXPECT_LT((x[threads - 1] - expected).norm(), 1e-10 * expected.norm()) << threads << " threads";
    EXPECT_LT((H * x[threads - 1] - rhs).norm(), 1e-9 * rhs.norm());
    NormalEquations bad = eq;
    bad.band[static_cast<size_t>(nn - 5) * width] = -1.0;  // a knot of the second half
    EXPECT_FALSE(f.Factorize(bad, Eigen::VectorXd::Zero(nc + nn)));
    Eigen::MatrixXd unused;
    EXPECT_FALSE(f.Solve(rhs, &unused));
  }
  EXPECT_EQ(x[0], x[1]);
}

// A tie between the scale and one knot's rotation: r = (s0 q_k.w - c) / sigma (another H_cn pattern, the same sizes).
struct Tie {
  double c, sigma;
  template <typename T>
  bool operator()(const T* qk, const T* s, T* r) const {
    r[0] = (s[0] * qk[3] - T(c)) / T(sigma);
    return true;
  }
};

// The whole matrix's pattern and symbolic factorisation are kept between solves (lm.cc WholeFactor): a problem of
// another structure with the same sizes must not take them, and one of the same structure reaches the same figures.
TEST(BandedLm, TheKeptWholeFactorisationServesOnlyAProblemOfTheSameStructure) {
  const auto tie = [](Track* t) {
    t->problem.AddResidual(new ceres::AutoDiffCostFunction<Tie, 1, 4, 2>(new Tie{0.9, 0.01}),
                           {t->q[10].data(), t->s}, Family::kPrior);
  };
  Track ref_tied(60, 4, tie);
  ceres::Solver::Summary rs;
  ceres::Solve(Options(), &ref_tied.problem.ceres(), &rs);
  ASSERT_EQ(rs.termination_type, ceres::CONVERGENCE) << rs.message;
  std::vector<double> first;
  for (int pass = 0; pass < 2; ++pass) {
    Track plain(60, 4);
    ceres::Solver::Summary sp;
    SolveBandedLm(Options(), Band(), &plain.problem, &sp, LmLinear::kWhole);
    EXPECT_EQ(sp.termination_type, ceres::CONVERGENCE) << sp.message;
    if (pass == 0) first = plain.Values();
    const std::vector<double> got = plain.Values();
    double worst = 0;
    for (size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(got[i] - first[i]));
    EXPECT_LT(worst, 1e-12) << "pass " << pass;
    Track tied(60, 4, tie);
    ceres::Solver::Summary st;
    SolveBandedLm(Options(), Band(), &tied.problem, &st, LmLinear::kWhole);
    EXPECT_EQ(st.termination_type, ceres::CONVERGENCE) << st.message;
    EXPECT_EQ(st.iterations.size(), rs.iterations.size()) << "pass " << pass;
    EXPECT_NEAR(st.final_cost, rs.final_cost, 1e-10 * rs.final_cost) << "pass " << pass;
    for (size_t i = 0; i < std::min(st.iterations.size(), rs.iterations.size()); ++i)
      EXPECT_NEAR(st.iterations[i].cost, rs.iterations[i].cost, 1e-8 * rs.iterations[i].cost)
          << "pass " << pass << " iteration " << i;
    const std::vector<double> want = ref_tied.Values(), tv = tied.Values();
    worst = 0;
    for (size_t i = 0; i < tv.size(); ++i) worst = std::max(worst, std::abs(tv[i] - want[i]));
    EXPECT_LT(worst, 1e-8) << "pass " << pass;
  }
}

class AbortAt : public ceres::IterationCallback {
 public:
  explicit AbortAt(int at) : at_(at) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    return s.iteration >= at_ ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  int at_;
};

TEST(BandedLm, StopsAtTheIterationLimitAndWhenACallbackAborts) {
  {
    Track tr(30, 5);
    ceres::Solver::Options so = Options();
    so.max_num_iterations = 2;
    ceres::Solver::Summary sum;
    SolveBandedLm(so, Band(), &tr.problem, &sum);
    EXPECT_EQ(sum.termination_type, ceres::NO_CONVERGENCE) << sum.message;
    EXPECT_EQ(sum.iterations.size(), 3u);
    EXPECT_LT(sum.final_cost, sum.initial_cost);
  }
  {
    Track tr(30, 5);
    ceres::Solver::Options so = Options();
    AbortAt abort(1);
    so.callbacks.push_back(&abort);
    ceres::Solver::Summary sum;
    SolveBandedLm(so, Band(), &tr.problem, &sum);
    EXPECT_EQ(sum.termination_type, ceres::USER_FAILURE);
    EXPECT_EQ(sum.iterations.size(), 2u);
  }
}

// A measurement whose first evaluation without Jacobians fails (the first trial step of both solvers: each
// evaluates the start with its Jacobians): that step is rejected, the radius shrinks, and the solve goes on to the
// same solution as Ceres's, which treats the step alike.
class FailsFirstTrial : public ceres::SizedCostFunction<1, 3> {
 public:
  explicit FailsFirstTrial(std::atomic<int>* trials) : trials_(trials) {}
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    if (!jac && (*trials_)++ == 0) return false;
    r[0] = 0.1 * (p[0][0] - 3.0);
    if (jac && jac[0]) jac[0][0] = 0.1, jac[0][1] = 0.0, jac[0][2] = 0.0;
    return true;
  }

 private:
  std::atomic<int>* trials_;
};

TEST(BandedLm, ATrialPointWhereAResidualCannotBeEvaluatedIsRejected) {
  std::atomic<int> ceres_trials{0}, lm_trials{0};
  Track a(20, 6, [&](Track* t) {
    t->problem.AddResidual(new FailsFirstTrial(&ceres_trials), {t->x[0].data()}, Family::kPrior);
  });
  Track b(20, 6, [&](Track* t) {
    t->problem.AddResidual(new FailsFirstTrial(&lm_trials), {t->x[0].data()}, Family::kPrior);
  });
  ceres::Solver::Options so = Options();
  so.num_threads = 1;
  ceres::Solver::Summary sa, sb;
  ceres::Solve(so, &a.problem.ceres(), &sa);
  SolveBandedLm(so, Band(), &b.problem, &sb);
  ASSERT_GE(sb.iterations.size(), 3u);
  EXPECT_FALSE(sb.iterations[1].step_is_successful);
  EXPECT_LT(sb.iterations[1].trust_region_radius, Options().initial_trust_region_radius);
  ASSERT_GE(sa.iterations.size(), 3u);
  EXPECT_FALSE(sa.iterations[1].step_is_successful);
  EXPECT_NEAR(sb.iterations[1].trust_region_radius, sa.iterations[1].trust_region_radius,
              1e-12 * sa.iterations[1].trust_region_radius);
  EXPECT_EQ(sb.termination_type, ceres::CONVERGENCE) << sb.message;
  EXPECT_EQ(sb.iterations.size(), sa.iterations.size());
  EXPECT_NEAR(sb.final_cost, sa.final_cost, 1e-10 * sa.final_cost);
}

TEST(BandedLm, RefusesAProblemItCannotSeeWhole) {
  Track tr(10, 7);
  std::atomic<int> trials{0};
  // A residual block added to Ceres directly is not among the problem's records.
  tr.problem.ceres().AddResidualBlock(new FailsFirstTrial(&trials), nullptr, tr.x[0].data());
  ceres::Solver::Summary sum;
  EXPECT_THROW(SolveBandedLm(Options(), Band(), &tr.problem, &sum), SolveError);
}

}  // namespace
}  // namespace rigcal
