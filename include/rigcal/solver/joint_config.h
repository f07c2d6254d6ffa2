// Configuration of the joint calibration (configs/joint.yaml): which blocks
// are estimated, fixed or given a prior (by name, never positional booleans),
// noise overrides, robust losses, the trajectory's knot spacing, the
// initialisation and the solver.
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "rigcal/io/dataset.h"
#include "rigcal/problem/selection.h"
#include "rigcal/residuals/robust.h"

namespace rigcal {

struct JointConfig {
  std::string file;  // where it was read from ("" = defaults)
  bool use_camera = true;
  bool use_imu = true;
  bool use_robot = true;
  // "robot": the arm carries the camera and the IMU; the spline is T_base_tool (robot clock).
  // "camera_imu": no robot (configs/camera_imu.yaml); the spline is T_target_cam on the PC clock, base = target
  // and tool = camera (T_base_target = T_tool_cam = identity, held), gravity is estimated in the target frame
  // and clock.offset is meaningless (held at 0); the camera-IMU time offset is clock.camera_latency.
  std::string rig = "robot";
  BlockSelection blocks;
  // `dataset_intrinsics:` what to do with the dataset's nominal intrinsics (problem.yaml camera.nominal_intrinsics,
  // e.g. EuRoC's published calibration) when the configuration gives no nominal.camera.intrinsics of its own:
  //   "fixed": held at them (camera.intrinsics fixed; configs/camera_imu.yaml);
  //   "start": the start value of the estimate (instead of Zhang's method);
  //   "ignore": not used (default: the intrinsics by Zhang's method and estimated).
  // Without nominal intrinsics in the dataset the key changes nothing.
  std::string dataset_intrinsics = "ignore";
  double knot_spacing = 0.04;  // s
  RobustLoss camera_loss{LossType::kHuber, 3.0};
  RobustLoss gyro_loss{LossType::kHuber, 5.0};
  RobustLoss accel_loss{LossType::kHuber, 5.0};
  RobustLoss robot_loss{LossType::kNone, 5.0};
  std::map<std::string, double> noise_overrides;  // NoiseSpec field name -> value
  // `imu_bias:` the IMU biases constant or random walks (README, IMU biases as random walks).
  //   model "auto" (default): a random walk for a sensor when the recording lasts longer than the sensor's
  //     characteristic time noise_density / random_walk (the dataset's figures): after that time the walk has moved
  //     the bias by more than the white noise lets a constant bias be known (EuRoC: gyro 8.7 s, accelerometer
  //     0.67 s, against 72 s); a random-walk density of 0 keeps it constant;
  //   "constant": constant biases; "random_walk": a walk for every sensor with a density > 0.
  // Knots every knot_spacing seconds (s) of the IMU's stamps, the last at the last sample; at most 120 intervals per
  // sensor (the knots are dense columns of the covariance), so a recording over 120 knot spacings gets wider knots.
  std::string bias_model = "auto";
  double bias_knot_spacing = 1.0;
  // `variance_components:` a noise scale per sensor group (corner pixels, gyro, accelerometer, robot rotation,
  // robot position, and each bias walk's density) estimated by Helmert's variance components,
  // sigma_k^2 <- sigma_k^2 ss_k / redundancy_k, solving again until every scale is within `tolerance` of 1
  // (at most max_rounds solves); the sigmas come from the noise so estimated. estimate: false keeps the dataset's
  // (or noise:'s) figures. probes: random probes of the redundancies' traces (Hutchinson).
  bool estimate_variance = true;
  // walk_densities: the bias walks' densities as components too (default false: the dataset's densities are the
  // prior, as Kalibr takes them; estimated, on EuRoC they grow 400-fold and the bias absorbs every error below 1 Hz).
  bool estimate_walk_variance = false;
  int variance_max_rounds = 6;
  double variance_tolerance = 0.03;
  int variance_probes = 8;
  // Initialisation.
  double clock_window = 60.0;   // s, +- around clock_center for the cross-correlation
  double clock_center = 0.0;    // s, centre of the search (DESIGN.md clock.offset)
  double clock_rate = 100.0;    // Hz, grid of the cross-correlation
  int init_max_images = 40;     // images for Zhang's method
  int init_hand_eye_images = 60;
  double init_min_rotation_deg = 5.0;  // hand-eye: minimum rotation between kept frames
  // Solver.
  int max_iterations = 60;
  int threads = 2;
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  int max_segment_rounds = 4;
  // solver.warm_trust_region: Levenberg-Marquardt's first trust-region radius in a solve that starts at a solution
  // (the variance components' and the time-correlation check's solves, a segment round); a cold start keeps Ceres's
  // 1e4. solver.loss_free_start_ratio: a cold start whose measurements' sum of squares exceeds this multiple of their
  // robust cost is first solved without the losses (0 turns it off). README, Speed.
  double warm_trust_region = 1e8;
  // solver.engine: "banded", rigcal's Levenberg-Marquardt on the banded-plus-arrow normal equations (problem/lm.h),
  // or "ceres", Ceres's SPARSE_NORMAL_CHOLESKY (the reference; the same iteration, J^T J formed by Ceres).
  std::string engine = "banded";
  double loss_free_start_ratio = 3.0;
  // solver.loss_free_trust_region: the first trust-region radius of that solve without the losses. Without them the
  // problem is plain least squares, whose Gauss-Newton model predicts each step's decrease (EuRoC imu_april: ratios
  // of actual to predicted 0.98-1.00 from the first step); Ceres's 1e4 held its steps back there (10 iterations, 3
  // with 1e8). A step that overshoots is rejected and the radius shrinks, as in any solve.
  double loss_free_trust_region = 1e8;
  // solver.intermediate_function_tolerance: the relative cost change at which a solve stops when the noise's
  // estimation (variance components) follows it; the final solve goes on to function_tolerance.
  double intermediate_function_tolerance = 1e-6;
  // Covariance / observability.
  double unobservable_ratio = 1e-10;  // eigenvalue / largest, scaled units
  // Degenerate motion (`degenerate:` in joint.yaml): before solving, the information at the initial estimate is
  // checked; for every direction the data cannot determine, the parameter with the largest part in it is
  //   "fix":   held at its start value (nominal or initialisation), status "held", no sigma (default);
  //   "prior": held by a Gaussian prior at its start value with sigma degenerate_prior_scale x the parameter's
  //            "weak" threshold (its sigma is then the prior's);
  //   "none":  left free (the solver may wander along the null direction).
  std::string degenerate_action = "fix";
  double degenerate_prior_scale = 1.0;
  // A direction is undetermined when its eigenvalue of the scaled information (unit diagonal) is below
  // degenerate_ratio x the largest. The full seed experiment's smallest is ~5e-5; motion that cannot determine a
  // parameter gives ~1e-7 and below (noise alone); a rotation-only recording ~6e-6.
  double degenerate_ratio = 1e-6;
  // Then, weakest first, a free parameter whose conditional sigma at the start exceeds degenerate_weak_factor x its
  // "weak" threshold (observability) is held too: the data add less than a prior would, and left free it wanders
  // and drags what is correlated with it. 0 turns this off. The largest multiple on the full seed experiment is 0.11,
  // on the short 0.17, on the tiny 0.21 (T_cam_imu.tx). After the solve the choice is made again at the solution
  // (README, Degenerate motion).
  double degenerate_weak_factor = 3.0;
  // "schur": Schur complement over the trajectory with CHOLMOD (default);
  // "ceres": ceres::Covariance with SPARSE_QR (SuiteSparse), the reference on small problems.
  std::string covariance_method = "schur";
  // covariance.time_correlation: per sensor group, the long-run ratio of its reduced scores (Newey-West over bins of
  // correlation_bin s, Bartlett over correlation_lags bins, against the row-by-row meat); where it exceeds what
  // independent errors give by chance (3 standard errors) the group's noise is scaled by its square root and the
  // problem solved again (README, Sigmas under errors correlated in time).
  bool time_correlation = true;
  double correlation_bin_s = 1.0;
  int correlation_lags = 4;
  bool quiet = false;
};

class YamlMap;
// `fixed_intrinsics:` of a configuration: a list of intrinsic names (fx fy cx cy k1 k2 p1 p2 k3 k4),
// empty when absent; InputError naming the key on an unknown name.
std::vector<std::string> ReadFixedIntrinsics(const YamlMap& root);

// The common keys of a `solver:` section (max_iterations >= 1, threads >= 1, the three tolerances) into any
// configuration with fields of those names (JointConfig, the static problems' configuration).
template <class Config, class Map>
void ReadSolverKeys(const Map& s, Config* c) {
  c->max_iterations = s.GetInt("max_iterations", c->max_iterations);
  c->threads = s.GetInt("threads", c->threads);
  c->function_tolerance = s.GetDouble("function_tolerance", c->function_tolerance);
  c->gradient_tolerance = s.GetDouble("gradient_tolerance", c->gradient_tolerance);
  c->parameter_tolerance = s.GetDouble("parameter_tolerance", c->parameter_tolerance);
  if (c->max_iterations < 1) s.Fail("max_iterations", "must be >= 1");
  if (c->threads < 1) s.Fail("threads", "must be >= 1");
}

// Defaults when path is empty; otherwise the strict reader (InputError with file, line and key).
JointConfig LoadJointConfig(const std::string& path);

// Applies noise_overrides to a dataset's noise figures.
NoiseSpec EffectiveNoise(const NoiseSpec& dataset_noise, const JointConfig& config);

}  // namespace rigcal
