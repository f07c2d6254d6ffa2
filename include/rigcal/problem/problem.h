// A calibration problem: one ceres::Problem, its block table (blocks.h) and its residual records, each tagged with
// its family (what it measures) so that the information (information.h), the residual statistics and the
// variance factor (result_builder.h) can be split per sensor.
//
// Build order (the same for every problem, so that Ceres sees the blocks in one order):
//   1. AddNuisance for the blocks to eliminate (added to Ceres at once, quaternions on the left manifold);
//   2. AddCalibration for every calibration block (Ceres sees it when a residual uses it);
//   3. table().ApplyHolds(holds) when degenerate motion holds parameters;
//   4. AddResidual for every measurement, AddSelectionPriors / AddHoldPriors / AddPrior;
//   5. Finalize (manifolds, constant blocks, information columns).
#pragma once

#include <ceres/ceres.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "rigcal/problem/blocks.h"

namespace rigcal {

struct InformationCache;  // information.cc: the accumulated information at the values it was computed at

// What a residual block measures.
//   kCorners:    target corners of one image (2 rows per corner, px whitened)
//   kImu:        one IMU sample (3 gyro rows, then 3 accelerometer rows)
//   kRobotPose:  one robot pose (3 rotation rows, then 3 position rows)
//   kTargetPose: one camera-from-target pose (pose_only: 3 rotation rows, then 3 position rows)
//   kPrior:      a prior or a degenerate-motion hold
//   kGyroWalk, kAccelWalk: the random-walk prior between two bias knots (3 rows; residuals/bias_walk.h)
enum class Family { kCorners, kImu, kRobotPose, kTargetPose, kPrior, kGyroWalk, kAccelWalk };
const char* FamilyName(Family f);

struct ResidualRecord {
  ceres::CostFunction* cost;  // owned by the problem
  std::vector<double*> params;
  Family family;
  int index;    // into the dataset stream (or the problem's own list), -1 for priors
  int segment;  // spline segment, -1 when none
  int camera = 0;  // kCorners: the camera (0, or k of problem.yaml more_cameras:); index is into its images
  std::vector<const ParamBlock*> blocks;  // params' entries of the block table (Finalize), null when absent
  // params[b]'s entry of the block table: the one Finalize stored, else (a record added after it) looked up.
  const ParamBlock* block(size_t b, const BlockTable& table) const {
    return blocks.size() == params.size() ? blocks[b] : table.Find(params[b]);
  }
};

class Problem {
 public:
  Problem();
  Problem(const Problem&) = delete;
  Problem& operator=(const Problem&) = delete;

  ceres::Problem& ceres() { return *problem_; }
  const ceres::Problem& ceres() const { return *problem_; }
  BlockTable& table() { return table_; }
  const BlockTable& table() const { return table_; }
  const std::vector<ResidualRecord>& records() const { return records_; }

  // A nuisance block (eliminated in the information), added to Ceres now.
  ParamBlock& AddNuisance(const std::string& name, double* data, int ambient, ManifoldKind manifold);
  // A calibration block with one name per tangent coordinate.
  ParamBlock& AddCalibration(const std::string& name,
                             double* data,
                             int ambient,
                             ManifoldKind manifold,
                             std::vector<std::string> tangent_names,
                             const BlockChoice* choice = nullptr);
  // A residual block (robust losses live inside the functors, residuals/robust.h).
  void AddResidual(ceres::CostFunction* cost, const std::vector<double*>& params, Family family, int index = -1,
                   int segment = -1, int camera = 0);
  // The priors of the selection: every used calibration block whose choice is kPrior, at choice->PriorMean()
  // with choice->prior_sigma (RotationPrior for a quaternion, VectorPrior otherwise); InputError naming `file`
  // and priors.<name>.mean when neither mean nor nominal is given.
  void AddSelectionPriors(const std::string& file);
  // The degenerate-motion holds with a sigma (BlockTable::ApplyHolds) as priors at the current value.
  void AddHoldPriors();
  // A vector prior on a block (sigma 1e12 = no weight on an entry).
  void AddPrior(double* data, const Eigen::VectorXd& mean, const Eigen::VectorXd& sigma);
  void Finalize();

  int num_calibration() const { return table_.num_calibration(); }
  int num_nuisance() const { return table_.num_nuisance(); }

  // information.cc's cache: the accumulated H (and the factored H_nn) at the parameter values, constant flags and
  // options it was computed with, so that the passes after a solve (variance components, time correlation,
  // covariance) evaluate the Jacobians once. Checked against every block's values on each use.
  std::shared_ptr<InformationCache>& information_cache() const { return info_cache_; }
  std::mutex& information_mutex() const { return info_mutex_; }

 private:
  std::unique_ptr<ceres::Problem> problem_;
  BlockTable table_;
  std::vector<ResidualRecord> records_;
  mutable std::shared_ptr<InformationCache> info_cache_;
  mutable std::mutex info_mutex_;
};

}  // namespace rigcal
