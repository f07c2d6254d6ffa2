# rigcal camera-IMU calibration WITHOUT a robot (rigcal solve problem.yaml --config configs/camera_imu.yaml --out DIR):
# the job people use Kalibr's imu-camera calibration for. The same joint engine as configs/joint.yaml with
# rig: camera_imu: the trajectory spline is the camera's pose in the target frame, T_target_cam(t), on the PC
# clock (camera and IMU stamps); there are no robot residuals, T_tool_cam and T_base_target are the identity
# (base = target, tool = camera) and clock.offset has no meaning (held at 0).
# Estimated: T_cam_imu (rotation + lever arm), the camera-IMU time offset clock.camera_latency
# (t_true = t_cam_stamp - latency), the IMU biases, gravity in the target frame (2 dof; magnitude from the
# dataset), the IMU's M when selected, and the intrinsics unless fixed.
# Every key is optional except format; unknown keys are rejected. Units: SI (m, rad, s, px).
format: rigcal-joint-1
rig: camera_imu

sensors:
  camera: true
  imu: true
  robot: false

# The dataset's nominal intrinsics (problem.yaml camera.nominal_intrinsics: EuRoC's published calibration, written by
# rigcal import euroc-april / euroc) are held (fixed), used as the start (start) or not used (ignore); without them
# in the dataset, or with nominal.camera.intrinsics below, the key changes nothing and the intrinsics are estimated.
dataset_intrinsics: fixed

blocks:
  camera.intrinsics: estimate     # or fixed, with nominal.camera.intrinsics (e.g. the EuRoC values)
  T_cam_imu.rotation: estimate
  T_cam_imu.translation: estimate
  imu.accel.M: fixed              # estimate to calibrate scale and non-orthogonality too
  imu.accel.bias: estimate
  imu.gyro.M: fixed
  imu.gyro.bias: estimate
  gravity: estimate               # direction in the target frame, initialised from the mean specific force
  clock.drift: fixed
  clock.camera_latency: estimate  # initialised by cross-correlating gyro and camera angular speeds (+-1 s)

fixed_intrinsics: [k3]

# nominal:
#   camera.intrinsics: [458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0]

trajectory:
  knot_spacing: 0.01              # s; hand-held motion is faster than a robot's (EuRoC: at 0.02 s the spline cannot follow it: gyro and accelerometer residuals 1.96 and 2.41 times their noise, at 0.01 s 1.07 and 1.52)

losses:
  camera: {type: huber, scale: 3.0}
  gyro: {type: huber, scale: 5.0}
  accel: {type: huber, scale: 5.0}

noise: {}                         # overrides of the dataset's noise figures (corner_px, gyro_noise_density, ...)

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
  clock_window: 0.5               # s, +- search of the camera latency
  clock_rate: 100.0               # Hz
  max_images: 40

solver:
  max_iterations: 60
  threads: 2
  # |cost change| / cost of a step below which the solve stops. 1e-8 here (1e-10 before): on EuRoC imu_april the
  # robust losses make the last stretch converge linearly (relative decreases of 1e-7 .. 1e-10 over ~20 iterations
  # of the first solve); stopping at 1e-8 gives every estimate within 0.0006 sigma and every sigma within 0.02 % of
  # the 1e-10 result, with 60 iterations in place of 89.
  function_tolerance: 1.0e-8
  gradient_tolerance: 1.0e-12
  parameter_tolerance: 1.0e-10
  max_segment_rounds: 4
  # banded: rigcal's Levenberg-Marquardt on the banded-plus-arrow normal equations (README, Speed; Ceres's iteration
  # and stopping rules, every record's J^T J on every thread); ceres: Ceres's SPARSE_NORMAL_CHOLESKY, the reference
  engine: banded
  # Speed (README, Speed): a solve that starts at a solution (after the variance components or the time-correlation
  # check changed the noise) starts Levenberg-Marquardt's trust region here (Ceres's 1e4 damps steps already in
  # Gauss-Newton's reach); a solve the noise's estimation follows stops at intermediate_function_tolerance (the final
  # one at function_tolerance); a start whose measurements' sum of squares is above loss_free_start_ratio x their
  # robust cost (far beyond the losses' scales: EuRoC's solvePnP start 19, the seed's 1.3) is solved without the
  # losses first (0: never), from a trust region of loss_free_trust_region (plain least squares: its Gauss-Newton
  # model predicts the steps; EuRoC 10 iterations from Ceres's 1e4, 3 from 1e8). intermediate_function_tolerance is
  # 1e-4 here (1e-6 before): the variance components and the time-correlation check re-weight the sensors after
  # every intermediate solve and the final solve goes on to function_tolerance; on EuRoC imu_april every estimate
  # within 0.005 sigma (both cameras 0.009) and every sigma within 0.16 % (0.24 %) of the 1e-6 result, 10 iterations
  # in place of 15.
  warm_trust_region: 1.0e8
  intermediate_function_tolerance: 1.0e-4
  loss_free_start_ratio: 3.0
  loss_free_trust_region: 1.0e8

# Sigmas under errors correlated in time (README): a real recording's errors persist over many frames and samples,
# which the model's covariance (independent errors) does not know. Per sensor, the long-run ratio of its scores over
# neighbouring time bins; where it exceeds what independent errors give by chance (3 standard errors) the sensor's
# noise is scaled by its square root and the problem solved again.
covariance:
  time_correlation: true
  correlation_bin: 1.0            # s
  correlation_lags: 4             # bins (Bartlett window)
