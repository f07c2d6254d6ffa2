// The one information and marginalisation path of every problem.
//
// Gauss-Newton information of the whitened residuals (robust losses applied inside the functors) in the tangent
// space of the block table: H = J^T J with J the tangent Jacobian (ambient Jacobian x PlusJacobian, fixed entries
// dropped). The nuisance blocks (table role kNuisance) are eliminated by the Schur complement
//   S = H_cc - H_cn H_nn^-1 H_nc        (calibration x calibration, the columns of BlockTable::CalibrationNames)
// with H_nn
//   kBanded:        banded (every residual touches nuisance columns within `band` of each other: the spline's four
//                   consecutive knots, 24 columns, band 48), factored by CHOLMOD (supernodal LLT);
//   kBlockDiagonal: block diagonal (`block` x `block`, 6 for a pose per image or station), each block by LDLT;
//   kNone:          no nuisance blocks: S = H_cc.
// Accumulated record by record (J is never stored), over `threads` threads (records split round-robin, the
// partial sums added in thread order).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <utility>
#include <vector>

#include "rigcal/problem/normal_equations.h"
#include "rigcal/problem/problem.h"

namespace rigcal {

enum class Elimination { kNone, kBanded, kBlockDiagonal };

// One record's whitened residuals and tangent Jacobians (for variance components and influence figures).
struct RecordJacobian {
  int record = -1;                                  // index into Problem::records()
  Eigen::VectorXd res;                              // m
  std::vector<std::pair<int, Eigen::MatrixXd>> jcb; // (first calibration column, m x free tangent) per block
  std::vector<std::pair<int, Eigen::MatrixXd>> jn;  // (first nuisance column, m x free tangent) per block
  // The calibration Jacobian as one dense m x nc matrix (zero outside jcb's blocks).
  Eigen::MatrixXd DenseJc(int nc) const {
    Eigen::MatrixXd jc = Eigen::MatrixXd::Zero(res.size(), nc);
    for (const auto& [col, J] : jcb) jc.middleCols(col, J.cols()) = J;
    return jc;
  }
};

struct InformationOptions {
  Elimination elimination = Elimination::kBanded;
  int band = 48;  // kBanded: rows col .. col + band - 1 of H_nn are kept (lower band)
  int block = 6;  // kBlockDiagonal: size of the diagonal blocks
  int threads = 1;
  // A record Ceres cannot evaluate (a corner behind the camera): left out (false, the joint's choice) or a
  // SolveError (true, the static problems').
  bool throw_on_failed_evaluation = false;
  // Keep H_cn and the diagonal blocks of H_nn in the result (projection uncertainty through the board poses).
  bool keep_blocks = false;
  // Called for every record (then on one thread).
  std::function<void(const RecordJacobian&)> visit;
  // ComputeGroupRedundancy: H factored whole, calibration and nuisance columns in one sparse matrix (kWhole), or
  // by blocks through the Schur complement (kBlocks; also the fallback when the whole H does not factor); the same
  // figures to rounding. kAuto: whole where WholeFactorIsCheaper (many calibration columns local in time, where the
  // block path's dense H_nn^-1 H_nc costs most: EuRoC camera_imu's 447 columns with its bias knots, 4.5 s a round
  // against 1.9 s); blocks otherwise, where that X is cheap and the time-correlation check and the covariance reuse it
  // (the seed experiment's 51 columns, each spanning the trajectory).
  enum class Factor { kAuto, kWhole, kBlocks };
  Factor redundancy_factor = Factor::kAuto;
};

// Whether the whole matrix H, factored with each calibration column eliminated right after the last nuisance column
// it meets (src/problem/whole_matrix.h), takes under a quarter of the flops of the banded arrow (the band, then the
// calibration columns' dense Schur complement), whose dense kernels are faster per flop than CHOLMOD's sparse ones:
// many calibration columns that each meet only a stretch of the trajectory (EuRoC camera_imu's 438 bias-knot columns
// of 447, alive about 21 at a time: 1 % of the arrow's flops) against columns that span it (the seed experiment's
// 51: the same flops). `width` is the band's. Decides LmLinear::kAuto (lm.h) and redundancy_factor kAuto.
bool WholeFactorIsCheaper(const Problem& problem, int width);

// The normal equations (normal_equations.h) at the problem's current values.
// Computed into *out, reusing its storage and that of *spare (the other threads' partial sums) when the sizes are
// unchanged: a solver's passes allocate nothing after the first.
void ComputeNormalEquations(const Problem& problem,
                            const InformationOptions& options,
                            NormalEquations* out,
                            std::vector<NormalEquations>* spare);
// Hands normal equations computed at the problem's current values to the information cache (Problem::
// information_cache), so that the information, the redundancies and the binned scores at these values reuse them
// (the solver's last accumulation, lm.h).
void CacheNormalEquations(const Problem& problem, const InformationOptions& options, NormalEquations equations);
// The cached normal equations moved out to *out (the cache emptied) when they were computed at the problem's
// current values under these options (the observability check's, for the solve that starts there); else false.
bool TakeCachedNormalEquations(const Problem& problem, const InformationOptions& options, NormalEquations* out);

struct Information {
  Eigen::MatrixXd S;       // num_calibration x num_calibration, symmetrised
  double chi2 = 0;         // sum of squared whitened (robust) residuals
  long num_residuals = 0;  // rows evaluated
  std::map<Family, double> chi2_by_family;
  std::map<Family, long> rows_by_family;
  int num_calibration = 0, num_nuisance = 0;
  Eigen::MatrixXd h_cn;                      // keep_blocks: num_calibration x num_nuisance
  std::vector<Eigen::MatrixXd> h_nn_blocks;  // keep_blocks and kBlockDiagonal: every diagonal block
};

// The information of a finalised problem at its current values. SolveError when H_nn is not positive definite.
Information ComputeInformation(const Problem& problem, const InformationOptions& options);

// Variance components (Helmert / Foerstner) need, per group of residual rows g, the whitened sum of squares ss_g
// and the redundancy red_g = rows_g - share_g, with the parameters' share share_g = tr(H^-1 H_g) (H the
// information of every free parameter, calibration and nuisance; H_g the part of it from group g's rows; the shares
// of all rows sum to the number of parameters). share_g is estimated with `probes` Rademacher vectors z
// (Hutchinson): share_g ~ mean over z of z^T H^-1 H_g z; for H_g's eigenvalues relative to H in [0, 1] its standard
// error is at most sqrt(2 share_g / probes) (parameters), small against redundancies of thousands of rows.
// `group(record, row)` maps a record's row to its group (0 .. num_groups - 1) or -1 (not a component: priors).
// Banded elimination only (the joint problem's); deterministic (seeded probes).
// Records on calibration blocks alone (priors between bias knots) get their share exactly, J S^-1 J^T per row.
struct GroupRedundancy {
  std::vector<double> ss, rows, share;
  std::vector<double> exact;                 // the part of share computed exactly
  bool whole_factor = false;                 // the shares came from H factored whole (else by blocks)
  std::vector<std::vector<float>> abs_rows;  // |r| of every row of each group
  double Redundancy(int g) const { return rows[g] - share[g]; }
  // Helmert's factor sqrt(ss / redundancy) of group g over its rows within `k` robust sigmas (the robust sigma
  // 1.4826 median|r| sqrt(rows / redundancy)): rows beyond are outliers that a robust loss down-weighs but that still
  // pull the sum of squares. The redundancy is scaled by the fraction of rows kept; a Gaussian loses 6e-5 of its rows
  // and 0.1 % of its sum of squares at k = 4. 1 when the group says nothing (redundancy below 0.5).
  double TrimmedFactor(int g, double k, int* rejected = nullptr) const;
};
// A row's group: from its record (family, camera, ...) and its row within the record; -1 for none.
using RowGroup = std::function<int(const ResidualRecord& record, int row)>;
GroupRedundancy ComputeGroupRedundancy(const Problem& problem,
                                       const InformationOptions& options,
                                       const RowGroup& group,
                                       int num_groups,
                                       int probes);

// The scores of the calibration parameters per group of rows and bin of time, with the nuisance columns
// eliminated: for row j (whitened residual r_j, tangent Jacobian rows J_c,j and J_n,j) its reduced score is
//   g_j = J_c,j^T r_j - H_cn H_nn^-1 J_n,j^T r_j                (num_calibration)
// (summed over all rows it is the reduced gradient, which vanishes at a least-squares solution). G[k] (num_calibration
// x num_bins) sums the g_j of group k's rows (group(record, row) = k) in each bin (bin(record) = b; -1 leaves a
// record out), and row_meat (num_calibration x num_groups) the squares g_j^2 of each group's rows. With errors
// independent between rows the Newey-West meat of the binned scores, sum over |b - b'| <= L of
// (1 - |b - b'| / (L + 1)) G_b G_b'^T, has the row meat's diagonal in expectation; with errors correlated in time it
// is larger (Newey and West 1987). Banded elimination only. The row meat is formed for *meat_columns only (all
// without the list, none with an empty one; the others' entries zero): it needs each row's reduced score, where G
// needs only sums over rows.
struct BinnedScores {
  std::vector<Eigen::MatrixXd> G;  // per group: num_calibration x num_bins
  Eigen::MatrixXd row_meat;        // num_calibration x num_groups
  std::vector<std::vector<long>> rows;  // per group and bin
};
BinnedScores ComputeBinnedScores(const Problem& problem,
                                 const InformationOptions& options,
                                 const std::function<int(const ResidualRecord&)>& bin,
                                 int num_bins,
                                 const RowGroup& group,
                                 int num_groups,
                                 const std::vector<int>* meat_columns = nullptr);

// The Newey-West (Bartlett) meat of time-ordered scores, the columns of G (parameters x times):
//   M = sum_t g_t g_t^T + sum_{l=1..lags} (1 - l / (lags + 1)) sum_t (g_t g_{t+l}^T + g_{t+l} g_t^T),
// and the spread of a variance ratio built on it when the scores are independent, sqrt(2 sum_{|l|<=lags} w_l^2 /
// times) (times: the columns that carry rows).
Eigen::MatrixXd NeweyWestMeat(const Eigen::MatrixXd& G, int lags);
double NeweyWestNullSpread(int lags, int times);

// The reference: ceres::Covariance (SPARSE_QR, SuiteSparse, losses applied) over the calibration blocks, inverted
// back to the information form (tests/problem compares it with ComputeInformation). SolveError when rank deficient.
Information ComputeCeresInformation(Problem& problem);

// Tangent Jacobian (m x free.size()) of one block from its ambient Jacobian `ja` (row-major m x ambient) at x:
// ja x PlusJacobian(x) for a quaternion, ja for a vector, then the columns `free`.
Eigen::MatrixXd TangentJacobian(
    const double* x, const double* ja, int m, int ambient, ManifoldKind manifold, const std::vector<int>& free);

}  // namespace rigcal
