// The whole normal matrix H + D of a trajectory problem as one sparse matrix for CHOLMOD, in an elimination order of
// its own, and its factorisation kept between the solves of problems of one structure. Internal to the problem layer
// (lm.cc's steps, information.cc's redundancies).
#pragma once

#include <Eigen/CholmodSupport>
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <memory>
#include <utility>
#include <vector>

#include "rigcal/problem/normal_equations.h"
#include "rigcal/problem/problem.h"

namespace rigcal {

// H + D for CHOLMOD: the pattern fixed once per structure from which blocks share a record (H_cc's and H_cn's entries
// whose blocks meet in a record, the band of H_nn; the whole of H_cc would tie every bias knot to every other and
// fill the factor), the values filled from the normal equations at each trial radius. Stored as the upper triangle in
// an elimination order of its own, which CHOLMOD takes as it is (natural ordering): the nuisance columns in their
// (time) order, and each calibration column right after the last nuisance column it meets (a calibration column
// meeting none, or the last one, at the end). A bias knot's columns, which meet about a second of the trajectory,
// are then eliminated as soon as that second is, and the factor's columns keep the band, the few bias knots alive at
// that time and the global columns: on EuRoC imu_april's 43 k band and 447 calibration columns the flops of AMD's
// ordering of the same pattern (0.21 GFLOP with a band of 48, against 0.62 with the whole H_cc) without its analysis. The upper triangle is what
// CHOLMOD's simplicial factorisation reads (the lower one it transposes at every factorisation). A long trajectory
// (kTwoWayMinColumns) is ordered as two halves that share no entry and a separator (halves()), which WholeFactor
// factors on two threads.
class WholeMatrix {
 public:
  // From this many nuisance columns on, the order has two halves and a separator (see halves()).
  static constexpr int kTwoWayMinColumns = 2048;

  WholeMatrix(const Problem& p, int width);

  // With two halves: the sizes n1, n2 of the first two position ranges, [0, n1) and [n1, n1 + n2), that share no
  // entry (the first half of the trajectory in time order, the second backwards in time, each with the calibration
  // columns that meet only it); the separator, the rest, is the nuisance columns at the cut and the calibration
  // columns that meet both halves or none. {0, 0} for one order (fewer than kTwoWayMinColumns nuisance columns).
  std::pair<int, int> halves() const { return {halves_[0], halves_[1]}; }

  // The values of H + diag(d) (d over all n columns, in the original order).
  void Fill(const NormalEquations& eq, const Eigen::VectorXd& d) {
    const double* from[3] = {eq.Hcc.data(), eq.Hcn.data(), eq.band.data()};
    double* values = H_.valuePtr();
    for (int s = 0; s < 3; ++s)
      for (const auto& [k, index] : sources_[s]) values[k] = from[s][index];
    for (int i = 0; i < nc_ + nn_; ++i) values[diagonal_[i]] += d[i];
  }

  // Whether the values are those of H + diag(d) for eq's H with 0 <= d_i <= relative x H_ii: every other entry the
  // same, to the bit. A factorisation of them then stands for H's own to that relative damping.
  bool HoldsNear(const NormalEquations& eq, double relative) const {
    const double* from[3] = {eq.Hcc.data(), eq.Hcn.data(), eq.band.data()};
    for (int s = 0; s < 3; ++s)
      for (const auto& [k, index] : sources_[s]) {
        const double h = from[s][index], v = H_.valuePtr()[k];
        if (v == h) continue;
        if (!diagonal_entry_[k] || !(v > h && v - h <= relative * h)) return false;
      }
    return true;
  }

  // The matrix itself (compressed, the upper triangle): CHOLMOD takes it without a copy (a Map of it was copied
  // into a matrix of Eigen's at every factorisation, 23 MB of fresh memory on EuRoC).
  const Eigen::SparseMatrix<double>& View() const { return H_; }

  // Right-hand sides (rows in the original column order) to the elimination order, and back.
  Eigen::MatrixXd ToOrder(const Eigen::MatrixXd& v) const {
    Eigen::MatrixXd out(v.rows(), v.cols());
    for (size_t J = 0; J < order_.size(); ++J) out.row(J) = v.row(order_[J]);
    return out;
  }
  Eigen::MatrixXd FromOrder(const Eigen::MatrixXd& v) const {
    Eigen::MatrixXd out(v.rows(), v.cols());
    for (size_t J = 0; J < order_.size(); ++J) out.row(order_[J]) = v.row(J);
    return out;
  }

 private:
  struct Entry {
    int row, col;  // positions in the elimination order, row <= col
    int source;    // 0: Hcc, 1: Hcn, 2: band
    long index;    // into that source's storage
  };
  // Entry (i, j), i >= j in the original order: the upper triangle of the elimination order holds it at (min, max).
  Entry Make(int i, int j, int source, long index) const {
    const int a = position_[i], b = position_[j];
    return {std::min(a, b), std::max(a, b), source, index};
  }

  int nc_, nn_, width_;
  int halves_[2] = {0, 0};
  std::vector<int> order_, position_;
  std::vector<int> diagonal_;
  std::vector<char> diagonal_entry_;  // per entry: on the diagonal
  std::vector<std::pair<int, long>> sources_[3];
  Eigen::SparseMatrix<double> H_;
};

// The whole matrix with CHOLMOD's symbolic factorisation (the ordering and the elimination tree), kept between the
// solves of problems of one structure: the variance components' and the time-correlation check's re-solves rebuild
// the problem with the same blocks and records (EuRoC camera_imu: the pattern 0.15 s and the analysis 0.37 s of
// each of its five solves), and the redundancies factor H itself on the same pattern. Entries are taken out while a
// solve uses them (concurrent solves of montecarlo each have their own).
struct WholeFactor {
  std::vector<int> key;
  std::unique_ptr<WholeMatrix> matrix;
  Eigen::CholmodSimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Upper> chol;
  bool analysed = false;
  // Two halves (WholeMatrix::halves): H = [H11 0 B1; 0 H22 B2; B1^T B2^T Hss] factored as L = [L1 0 0; 0 L2 0;
  // Y1^T Y2^T Ls], L1 and L2 by CHOLMOD on two threads (each its own CHOLMOD), Yk = Lk^-1 Bk (a separator column's
  // solve from its first entry in the half), Ls Ls^T = Hss - Y1^T Y1 - Y2^T Y2 (dense).
  struct TwoWay;
  std::shared_ptr<TwoWay> two_way;
  bool one_way = false;  // a half's column had an entry outside it: factored as one matrix
  int threads = 2;

  // Factors H + diag(d) (d over all columns in their original order); false when it is not positive definite.
  bool Factorize(const NormalEquations& eq, const Eigen::VectorXd& d);
  // Whether the last factorisation succeeded and was of eq's H + diag(d) with 0 <= d_i <= relative x H_ii (the
  // Levenberg-Marquardt step at a solve's last point, its damping 1 / radius of the diagonal).
  bool FactorsNear(const NormalEquations& eq, double relative) const {
    return factored && matrix && matrix->HoldsNear(eq, relative);
  }
  bool factored = false;
  // x = (H + D)^-1 b for the last factorisation (b's rows in the original column order); false when the solve fails
  // or is not finite.
  bool Solve(const Eigen::MatrixXd& b, Eigen::MatrixXd* x);
};

// The kept factorisation of the problem's structure (or a new one, not yet analysed), and back when done. threads:
// how many the two halves' factorisations and solves may use (1 or 2; the result is the same).
std::unique_ptr<WholeFactor> TakeWholeFactor(const Problem& p, int width, int threads);
void ReturnWholeFactor(std::unique_ptr<WholeFactor> f);

}  // namespace rigcal
