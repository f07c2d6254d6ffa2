// The block table of a problem: every Ceres parameter block by name, with its manifold, its fixed tangent entries,
// the names of its tangent coordinates, its role and its column in the information (information.h).
//
//   calibration blocks: what the result reports (intrinsics, T_tool_cam, ...); columns 0 .. num_calibration-1 of S;
//   nuisance blocks:    eliminated by the Schur complement before the covariance (spline knots, per-image or
//                       per-station poses); columns 0 .. num_nuisance-1 of H_nn, in the order they were added.
// Manifolds: kVector (R^n; fixed entries by a ceres::SubsetManifold, all fixed = constant block) or kQuaternion
// (LeftQuaternionManifold of residuals/manifolds.h: full-angle left perturbation, tangent = DESIGN.md's phi; a
// rotation is fixed whole or held by a stiff prior, never by a subset).
#pragma once

#include <ceres/ceres.h>

#include <deque>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "rigcal/problem/selection.h"
#include "rigcal/residuals/manifolds.h"

namespace rigcal {

enum class ManifoldKind { kVector, kQuaternion };
enum class BlockRole { kCalibration, kNuisance };

struct ParamBlock {
  std::string name;  // block name (configurations' `blocks:` keys for calibration blocks)
  double* data = nullptr;
  int ambient = 0;
  ManifoldKind manifold = ManifoldKind::kVector;
  BlockRole role = BlockRole::kCalibration;
  const BlockChoice* choice = nullptr;             // the selection's treatment (nullptr: estimated unless fixed below)
  std::vector<int> fixed;                          // fixed tangent entries, sorted; all of them = a constant block
  std::vector<std::string> tangent_names;          // one per tangent coordinate; after Finalize the free ones only
  std::vector<std::pair<int, double>> held_sigma;  // tangent entry, prior sigma (degenerate-motion holds)
  bool used = false;                               // a residual refers to it (calibration blocks; nuisance always)
  int offset = -1;  // first column among its role's free tangent coordinates; -1 constant or unused
  int free = 0;     // free tangent size (after Finalize)

  int tangent_size() const { return manifold == ManifoldKind::kQuaternion ? 3 : ambient; }
  bool IsFixed(int entry) const;
  std::vector<int> FreeEntries() const;  // tangent entries not fixed, ascending
};

class BlockTable {
 public:
  // Adds a block; `tangent_names` has one name per tangent coordinate (may be empty for nuisance blocks). A
  // calibration block whose choice is kFixed is fixed whole. The reference stays valid (a deque).
  ParamBlock& Add(const std::string& name,
                  double* data,
                  int ambient,
                  ManifoldKind manifold,
                  BlockRole role,
                  std::vector<std::string> tangent_names = {},
                  const BlockChoice* choice = nullptr);
  // Fixes one tangent entry (idempotent).
  void Fix(ParamBlock* b, int entry);
  // Degenerate-motion holds (tangent name -> sigma): sigma 0 fixes a vector entry (a rotation axis gets a stiff
  // prior of 1e-9 rad instead), sigma > 0 asks for a Gaussian prior at the current value (Problem::AddHoldPriors).
  void ApplyHolds(const std::map<std::string, double>& holds);

  ParamBlock* Find(const double* data);
  const ParamBlock* Find(const double* data) const;
  const ParamBlock* Find(const std::string& name) const;
  void MarkUsed(const double* data);

  // Assigns the columns (used, not constant blocks) and sets the manifolds / constant blocks on `problem` for
  // calibration blocks; the free tangent names replace the full ones. Called once, after every residual.
  void Finalize(ceres::Problem* problem);

  int num_calibration() const { return n_calibration_; }
  int num_nuisance() const { return n_nuisance_; }
  // Names of the free calibration coordinates in column order (the rows / columns of S).
  std::vector<std::string> CalibrationNames() const;
  const std::deque<ParamBlock>& blocks() const { return blocks_; }
  std::deque<ParamBlock>& blocks() { return blocks_; }
  // The manifold every quaternion block uses.
  const LeftQuaternionManifold* quaternion_manifold() const { return &quat_; }
  LeftQuaternionManifold* quaternion_manifold() { return &quat_; }

 private:
  std::deque<ParamBlock> blocks_;
  std::unordered_map<const double*, size_t> index_;
  LeftQuaternionManifold quat_;
  std::vector<std::unique_ptr<ceres::SubsetManifold>> subsets_;
  int n_calibration_ = 0, n_nuisance_ = 0;
};

}  // namespace rigcal
