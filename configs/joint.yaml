# rigcal joint calibration (rigcal solve --config configs/joint.yaml).
# Every key is optional except format; unknown keys are rejected. Units: SI (m, rad, s, px).
format: rigcal-joint-1

sensors:            # which residuals enter the problem
  camera: true      # target corners (reprojection)
  imu: true         # gyro + accelerometer, one block per sample
  robot: true       # robot pose residuals on the trajectory spline

# Per block: estimate | fixed | prior. "fixed" holds the block at its nominal value (below) or its
# initialisation; "prior" adds a Gaussian prior from `priors:`. T_tool_cam / T_base_target / T_cam_imu
# may be given whole or as .rotation / .translation.
blocks:
  camera.intrinsics: estimate     # fx fy cx cy k1 k2 p1 p2 k3 (OpenCV order)
  T_tool_cam: estimate            # hand-eye
  T_base_target: estimate         # robot-world
  T_cam_imu.rotation: estimate    # IMU axes against the camera
  T_cam_imu.translation: estimate # the IMU lever arm p_cam_imu
  imu.accel.M: estimate           # lower-triangular: 3 scales + 3 non-orthogonalities
  imu.accel.bias: estimate        # constant
  imu.gyro.M: estimate            # full 3x3
  imu.gyro.bias: estimate         # constant
  gravity: estimate               # direction in base (2 dof); magnitude from the dataset
  clock.offset: estimate          # t_robot = t_pc + offset
  clock.drift: fixed              # 0 unless estimated
  clock.camera_latency: fixed     # t_true = t_cam_stamp - latency

fixed_intrinsics: []              # e.g. [k3] to hold k3 at its start value

# nominal:                        # start values (block layout; rotations as rotation vectors, rad)
#   T_cam_imu.translation: [0.0, 0.0, 0.12]
# priors:                         # for blocks in mode "prior": mean (default: nominal) and sigma per entry
#   T_cam_imu.translation: {mean: [0.0, 0.0, 0.12], sigma: [0.01, 0.01, 0.01]}

trajectory:
  knot_spacing: 0.04              # s, uniform cubic B-spline knots on SO(3) x R3

losses:                           # robust loss per sensor, scale in sigmas of the whitened residual
  camera: {type: huber, scale: 3.0}   # per corner
  gyro: {type: huber, scale: 5.0}     # per gyro triad
  accel: {type: huber, scale: 5.0}    # per accelerometer triad
  robot: {type: none, scale: 5.0}    # per rotation and per position triad of a robot pose

noise: {}                         # overrides of the dataset's noise figures (same keys as problem.yaml noise:)

# The IMU biases (README, IMU biases as random walks): model auto makes a sensor's bias a random walk when the
# recording lasts longer than its characteristic time noise_density / random_walk (the dataset's figures; a
# random-walk density of 0 keeps it constant), with knots every knot_spacing s and the dataset's density as the
# prior between them; constant | random_walk force the choice. result.yaml imu_bias: says what was chosen and why;
# imu_bias.csv holds every knot with its sigma.
imu_bias:
  model: auto
  knot_spacing: 1.0               # s

# Noise estimated from the data (README, Noise estimated from the data): a variance component per sensor group
# (corner pixels, gyro, accelerometer, robot rotation, robot position), Helmert's sigma^2 <- sigma^2 ss / redundancy,
# solved again until every factor is within tolerance of 1 (or of its own standard error); the sigmas use the noise
# so estimated. result.yaml variance_components: gives both figures. walk_densities: true estimates the bias walks'
# densities too (off: the dataset's are the prior, as Kalibr takes them).
variance_components:
  estimate: true
  walk_densities: false
  max_rounds: 6
  tolerance: 0.03

init:
  clock_window: 60.0              # s, cross-correlation search +- window around clock_center
  clock_center: 0.0               # s
  clock_rate: 100.0               # Hz, resampling grid of the angular-speed signals
  max_images: 40                  # images for Zhang's method
  hand_eye_images: 60             # frames for the robot-world/hand-eye initialisation
  min_rotation_deg: 5.0           # frames closer in tool orientation than this are dropped

solver:
  max_iterations: 60
  threads: 2
  function_tolerance: 1.0e-10
  gradient_tolerance: 1.0e-12
  parameter_tolerance: 1.0e-10
  max_segment_rounds: 4           # rebuilds when the clock moves measurements to other spline segments
  # banded: rigcal's Levenberg-Marquardt on the banded-plus-arrow normal equations (README, Speed; Ceres's iteration
  # and stopping rules, every record's J^T J on every thread); ceres: Ceres's SPARSE_NORMAL_CHOLESKY, the reference
  engine: banded
  # Speed (README, Speed): a solve that starts at a solution (after the variance components or the time-correlation
  # check changed the noise) starts Levenberg-Marquardt's trust region here (Ceres's 1e4 damps steps already in
  # Gauss-Newton's reach); a solve the noise's estimation follows stops at intermediate_function_tolerance (the final
  # one at function_tolerance); a start whose measurements' sum of squares is above loss_free_start_ratio x their
  # robust cost (far beyond the losses' scales: EuRoC's solvePnP start 19, the seed's 1.3) is solved without the
  # losses first (0: never), from a trust region of loss_free_trust_region (plain least squares: its Gauss-Newton
  # model predicts the steps; EuRoC 10 iterations from Ceres's 1e4, 3 from 1e8).
  warm_trust_region: 1.0e8
  intermediate_function_tolerance: 1.0e-6
  loss_free_start_ratio: 3.0
  loss_free_trust_region: 1.0e8

degenerate:                       # motion that cannot determine some parameters (pure translation, one rotation
  action: fix                     # axis, no motion): before solving, each direction the information at the start
  prior_scale: 1.0                # leaves undetermined is held: fix (at its start value) | prior (Gaussian, sigma =
                                  # prior_scale x the parameter's "weak" threshold) | none (left free); warned
  ratio: 1.0e-6                   # undetermined: scaled eigenvalue / largest below this (full experiment: ~5e-5)
  weak_factor: 3.0                # then held too, weakest first: sigma at the start above weak_factor x the
                                  # parameter's weak threshold (observability); 0 = off

covariance:
  unobservable_ratio: 1.0e-10     # scaled eigenvalue / largest below which a direction is unobservable
  time_correlation: true          # per sensor: noise scaled by its errors' correlation in time, beyond chance
  correlation_bin: 1.0            # s, bins of the scores
  correlation_lags: 4             # bins, Bartlett window (errors correlated over up to ~5 s)
