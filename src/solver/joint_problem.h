// The joint problem on the problem layer (problem/problem.h): the calibration blocks of a CalibState, the spline
// knots as nuisance blocks, and the robot pose, image and IMU residuals of a dataset (private to src/solver).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "rigcal/io/dataset.h"
#include "rigcal/problem/information.h"
#include "rigcal/problem/problem.h"
#include "rigcal/residuals/bias_walk.h"
#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/imu_residual.h"
#include "rigcal/residuals/robot_pose_residual.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {

// Whitening sigmas of the five measurement kinds (IMU densities times sqrt(rate)).
// The whitening of every residual family: corner px, gyro rad/s and accelerometer m/s^2 per sample, robot m and
// rad, and the bias walks' densities (rad/s^2/sqrt(Hz), m/s^3/sqrt(Hz)).
struct NoiseStd {
  double corner_px = 1, gyro = 1, accel = 1, robot_pos = 1, robot_rot = 1, gyro_walk = 0, accel_walk = 0;
  // Cameras 1, 2, ... (more_cameras): each its own pixel noise (px; the variance components estimate each camera's);
  // a camera not listed has camera 0's corner_px.
  std::vector<double> cam_corner_px;
  double Corner(int camera) const {
    return camera >= 1 && camera <= static_cast<int>(cam_corner_px.size()) ? cam_corner_px[camera - 1] : corner_px;
  }
};

NoiseStd Whitening(const Dataset& d, const NoiseSpec& n);

// Over the measurements under a robust loss (corners, gyro and accelerometer triads, robot positions and rotations)
// at the state s: their whitened sum of squares over the sum of their losses rho (joint_residuals.cc); 1 when no loss
// is robust. Near 1 when few lie far beyond their loss's scale; a Huber residual at k scales adds k^2 to the first
// and 2k - 1 to the second.
double LossRatioAt(const Dataset& d, const CalibState& s, const JointConfig& c, const NoiseStd& noise);

class JointProblem {
 public:
  // holds: tangent names held because the motion cannot determine them (degenerate.action), BlockTable::ApplyHolds.
  JointProblem(const Dataset& d,
               const JointConfig& c,
               const NoiseStd& noise,
               CalibState* s,
               const std::map<std::string, double>& holds = {});

  Problem& problem() { return problem_; }
  const Problem& problem() const { return problem_; }
  int skipped_images() const { return skipped_images_; }
  int skipped_imu() const { return skipped_imu_; }
  int num_calib_tangent() const { return problem_.num_calibration(); }
  std::vector<std::string> CalibrationNames() const { return problem_.table().CalibrationNames(); }

  // How many image/IMU residuals no longer lie in the spline segment they were built for.
  int SegmentChanges() const;

  // The whitening of every measurement set to `noise` in place, for a re-solve with re-estimated noise (the variance
  // components', the time-correlation check's): the same residuals as a problem built again with it, without
  // building them (EuRoC imu_april: 0.045 s a build and its teardown). The information cache is dropped (its key
  // holds the values, not the weights). False, changing nothing, when a build now would give other residuals: a
  // measurement in another spline segment, or on the spline where the build left it out, or the reverse.
  bool Renoise(const NoiseStd& noise);

  // The information of the calibration blocks with the trajectory marginalised (banded knots, CHOLMOD), or
  // ceres::Covariance's (covariance.method: ceres).
  Information ComputeInformation(const std::string& method);

 private:
  void DefineBlocks(const std::map<std::string, double>& holds);
  void DefineCameraBlocks();
  std::vector<double*> Knots(int seg);
  void AddRobotResiduals();
  void AddImageResiduals();
  void AddImuResiduals();
  void AddClockPriors();
  void AddBiasWalkPriors();
  // Each measurement's spline segment at the current clock, -1 where the build leaves it out: the robot poses, each
  // camera's images, the IMU samples (the order of located_).
  std::vector<int> Locations() const;
  bool LocateRobot(int i, int* seg, double* u) const;
  bool LocateImage(int camera, int i, int* seg, double* u) const;
  bool LocateImu(int i, int* seg, double* u) const;

  const Dataset& d_;
  const JointConfig& c_;
  NoiseStd noise_;
  CalibState* s_;
  Problem problem_;
  std::vector<BlockChoice> camera_choices_;  // cameras 1, 2, ...: their intrinsics' choices (the table points here)
  int skipped_images_ = 0, skipped_imu_ = 0;
  // What Renoise sets: the measurements' residuals (owned by problem_; images with their camera), the walks' priors
  // (gyro or accelerometer), and where the build located each measurement (Locations()).
  std::vector<RobotPoseResidual*> robot_residuals_;
  std::vector<std::pair<int, ImageResidual*>> image_residuals_;
  std::vector<ImuResidual*> imu_residuals_;
  std::vector<std::pair<BiasWalkPrior*, bool>> walk_priors_;
  std::vector<int> located_;
};

}  // namespace rigcal
