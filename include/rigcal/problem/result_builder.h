// The one result builder of every problem: the estimates with their statuses and sigmas and the covariance block
// (one estimate-status loop), the residual statistics per sensor under one set of keys, and one definition of the
// a-posteriori variance factor.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "rigcal/core/pose.h"
#include "rigcal/io/result.h"
#include "rigcal/problem/observability.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

// result.yaml `residuals:` keys, one per sensor, the same in every problem.
namespace sensor_key {
constexpr const char* kCamera = "camera";                            // px, per corner (2 components)
constexpr const char* kGyro = "gyro";                                // rad/s, per sample (3)
constexpr const char* kAccel = "accel";                              // m/s^2, per sample (3)
constexpr const char* kRobotPosition = "robot_position";             // m, per pose (3)
constexpr const char* kRobotRotation = "robot_rotation";             // rad, per pose (3, rotation vector)
constexpr const char* kTargetPosePosition = "target_pose_position";  // m, per camera-from-target pose (3)
constexpr const char* kTargetPoseRotation = "target_pose_rotation";  // rad, per camera-from-target pose (3)
}  // namespace sensor_key

// The per-pose residual file of the problems on camera-from-target poses (pose_only, pose_pairs), written beside
// result.yaml: one row per pose used, the unwhitened 6-vector of the problem's residual (rotation Log(R_pred
// R_meas^T) in rad, position p_pred - p_meas in m, both in the camera frame).
constexpr const char* kTargetPoseResidualsFile = "residuals_target_pose.csv";
constexpr const char* kTargetPoseResidualsHeader = "stamp_ns,dr_x,dr_y,dr_z,dp_x,dp_y,dp_z\n";
std::string TargetPoseResidualRow(int64_t stamp_ns, const Eigen::Matrix<double, 6, 1>& r);

// Residual statistics per sensor: count (residual vectors), rms per component in the sensor's unit, max of one
// vector's norm, outliers (whitened squared norm beyond the loss's scale^2), normalized_rms (rms of the whitened
// components: e / sigma, no robust loss).
class ResidualStats {
 public:
  // One residual vector of `components` components with squared norm e2 (sensor unit^2), noise sigma per
  // component; `loss` nullptr = no outlier count.
  void Add(const std::string& key,
           const char* unit,
           double e2,
           int components,
           double sigma,
           const RobustLoss* loss = nullptr);
  // The sensors seen, keyed as above.
  std::map<std::string, SensorResiduals> Finish() const;

 private:
  struct Acc {
    double ss = 0, ssw = 0, mx = 0;
    long n = 0, comps = 0, outl = 0;
    std::string unit;
  };
  std::map<std::string, Acc> acc_;
};

// The a-posteriori variance factor, the same in every problem:
//   chi2 / (rows - parameters),
// chi2 the sum of squared whitened residuals at the solution as solved (noise figures as configured, robust losses
// applied, priors included), rows the residual rows, parameters the free tangent coordinates (calibration and
// nuisance). 0 when rows <= parameters. 1 when the configured noise is right.
double VarianceFactor(double chi2, long rows, long parameters);

// A pose as result.yaml's extra sections list one (a per-image board pose): {tx, ty, tz (m), rx, ry, rz (rotation
// vector of R, rad)}.
YAML::Node PoseNode(const Pose& T);

// Derived scalars (e.g. gravity.x from the two tilt coordinates): name -> (tangent name, d scalar / d coordinate)
// terms; empty for a scalar that is itself a tangent coordinate.
using DerivedTerms = std::function<std::vector<std::pair<std::string, double>>(const std::string& name)>;

// The one estimate-status loop: for every estimate of r->estimates (values already set)
//   "held"          when holds.Fixes(name) (degenerate motion, action fix): no sigma;
//   "fixed"         when neither it nor any of its derived terms is a free coordinate of m;
//   "unobservable"  when one of its coordinates is not observable: no sigma;
//   "estimated"     otherwise, sigma = sqrt(G cov G^T) with G the tangent (or derived) gradient.
// Sets r->covariance_names (the estimated ones, in estimate order) and r->covariance = G cov G^T, scaled by
// cov_scale (e.g. sigma_hat^2 when the noise is estimated from the residuals).
void FillEstimates(
    const Marginal& m, const HoldSet* holds, const DerivedTerms& derived, Result* r, double cov_scale = 1.0);

}  // namespace rigcal
