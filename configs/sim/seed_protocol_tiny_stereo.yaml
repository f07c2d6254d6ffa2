# rigcal simulate: the seed's experiment, TINY (prefix, 4 s per axis, 10 s experiment), with a second camera beside
# camera 0 (more_cameras: a stereo head on the tool) for the tests; otherwise as configs/sim/seed_protocol_tiny.yaml.
# Every key is optional (the value written here is the default); unknown keys are rejected.
# Frames: base (robot base, z up), tool (robot flange), cam (optical: x right, y down, z along the axis),
# imu (accelerometer triad), target (checkerboard sheet on the floor, points on z = 0).
# Poses T_a_b: translation = p_a_b (origin of b in a) [m], rotation = rotation vector of R_a_b [rad].

seed: 1                       # random seed (rigcal simulate --seed N overrides it)
name: seed_protocol_tiny_stereo  # dataset name (problem.yaml `name`)
motion: full                  # full | pure_translation | no_translation | single_axis_rotation | static

rates:
  camera: 30                  # Hz, image rate
  imu: 200                    # Hz, IMU sample rate
  robot: 100                  # Hz, robot pose logging rate

logging:
  pc_lead: 1.5                # s, PC (camera + IMU) logging starts this long before the robot's motion
  pc_tail: 1.0                # s, and ends this long after it

trajectory:
  ramp: 1.0                   # s, C3 smoothstep ramp of every segment's amplitude at both ends
  home_height: 0.6            # m, camera above the board centre at rest (tool z pointing down)
  time_sync:                  # time-calibration prefix: sine along BASE x, then still
    amplitude: 0.2            # m, peak (0.4 m peak to peak, the seed's "wavelength 40 cm")
    frequency: 0.25           # Hz
    cycles: 1                 # full periods of the sine
    still: 2.0                # s without motion after the sine
  axes:                       # single-axis excitations along / about the TOOL axes x, y, z, roll, pitch, yaw
    translation_amplitude: 0.2  # m, peak
    rotation_amplitude: 0.2   # rad, peak
    frequency: 0.25           # Hz
    duration: 4               # s per axis (1 cycle)
    gap: 1.0                  # s still between axes and before the experiment
  experiment:                 # smooth 6-dof motion, three incommensurate sines per channel
    duration: 10              # s
    translation_amplitude: 0.12  # m, bound of each translation channel (home tool x, y, z)
    rotation_amplitude: 0.3   # rad, bound of each rotation channel (yaw, pitch, roll)
    max_frequency: 0.6        # Hz, highest sine frequency

camera:
  model: pinhole-radtan       # pinhole-radtan | equidistant
  width: 1280                 # px
  height: 1024                # px
  fx: 650.0                   # px
  fy: 648.0                   # px
  cx: 641.3                   # px, (0, 0) = centre of the upper-left pixel
  cy: 508.7                   # px
  distortion: [-0.12, 0.08, 0.0004, -0.0003, -0.02]   # [k1, k2, p1, p2, k3] (equidistant: [k1, k2, k3, k4])
  corner_noise: 0.3           # px, std of each corner coordinate
  corner_noise_correlation: 0.0  # s, correlation time of each corner's noise over the images (0: white)
  min_corners: 8              # images with fewer visible corners are dropped

more_cameras:                 # cameras 1, 2, ... riding with camera 0 (a stereo head); camera 0 is camera: above
  - model: pinhole-radtan     # the keys of camera: (corner noise and min_corners are camera 0's)
    width: 1280               # px
    height: 1024              # px
    fx: 655.0                 # px
    fy: 653.5                 # px
    cx: 630.5                 # px
    cy: 515.2                 # px
    distortion: [-0.11, 0.075, -0.0002, 0.0005, -0.018]
    T_cam0_cam:               # camera 1 in camera 0: p_cam0 = T_cam0_cam p_cam1
      translation: [0.12, 0.002, -0.001]   # m, a 12 cm baseline along camera 0's x
      rotation: [0.01, -0.03, 0.02]        # rad, rotation vector
    camera_latency: 0.0       # s, exposed with camera 0 (a synchronised pair)

target:                       # checkerboard lying on the floor
  rows: 6                     # inner corners along target y
  cols: 9                     # inner corners along target x
  square: 0.06                # m

imu:
  gyro_noise_density: 1.7e-4  # rad/s/sqrt(Hz)
  accel_noise_density: 2.0e-3 # m/s^2/sqrt(Hz)
  gyro_bias_random_walk: 0.0  # rad/s^2/sqrt(Hz) (0: constant bias)
  accel_bias_random_walk: 0.0 # m/s^3/sqrt(Hz)
  # accelerometer M_a, lower-triangular [M00 0 0; M10 M11 0; M20 M21 M22]: diagonal = scale factors,
  # below = non-orthogonality of the triad (the imu frame is defined by the accel axes), [1]
  accel_M: [1.002, 0.0012, 0.997, -0.0021, 0.0016, 1.0015]      # [M00, M10, M11, M20, M21, M22]
  # gyro M_g, full 3x3 row-major: scale, non-orthogonality and gyro-to-accel misalignment, [1]
  gyro_M: [0.9985, 0.0021, -0.0012, -0.0017, 1.0027, 0.0009, 0.0019, -0.0011, 0.9968]
  accel_bias: [0.045, -0.031, 0.078]    # m/s^2
  gyro_bias: [0.0021, -0.0013, 0.0017]  # rad/s

gravity:
  magnitude: 9.81             # m/s^2
  tilt: [0.0021, -0.0014]     # rad, tilt of the base about base x and y: g_base = Exp([tx, ty, 0]) (0, 0, -g)

T_tool_cam:                   # camera in the tool frame: looking along tool z, a few cm off the flange axis
  translation: [0.021, -0.034, 0.052]   # m
  rotation: [0.021, -0.016, 0.035]      # rad (about 2.5 deg)
T_base_target:                # the sheet on the floor: 0.6 m in front of the base, yawed 25 deg, slightly tilted
  translation: [0.6, 0.05, 0.004]       # m (z a few mm: the stepwise protocol's z = 0 is visibly wrong)
  rotation: [0.0043, -0.0031, 0.4363]   # rad (tilt about 0.3 deg, yaw 25 deg)
T_cam_imu:                    # IMU in the camera frame: lever arm 12 cm along the camera z axis
  translation: [0.003, -0.002, 0.12]    # m
  rotation: [0.017, -0.011, 0.026]      # rad (about 1.9 deg)

clock:                        # t_robot = (1 + drift) t_pc + offset; camera exposure at t_cam_stamp - camera_latency
  offset: -3.7                # s (PC stamps positive: the robot's t = 0 is PC time 3.7 s)
  drift: 0.0                  # 1
  camera_latency: 0.0         # s

robot:                        # pose noise of the controller's reports: p + n, Exp(n_r) R
  position_noise: 1.0e-4      # m, std per axis
  rotation_noise: 1.0e-4      # rad, std per axis

marks:                        # calibration marks on the sheet (outside the board), touched with the tool tip
  sigma: 0.01                 # m, std per axis of the measured position in base
  points:
    - {name: A, point_in_target: [-0.06, -0.06, 0.0]}   # m
    - {name: B, point_in_target: [0.54, -0.06, 0.0]}    # m

outliers:
  corner_fraction: 0.0        # fraction of corners replaced by gross outliers
  corner_min_px: 20           # px, outlier displacement from the true corner, at least
  corner_max_px: 60           # px, at most
  imu_fraction: 0.0           # fraction of IMU samples with a spike
  gyro_spike: 0.5             # rad/s, spike on each gyro axis (random sign)
  accel_spike: 5.0            # m/s^2, spike on each accelerometer axis (random sign)

# Overrides of ground-truth scalars by their DESIGN.md names, applied last, e.g.
#   truth: {clock.offset: -2.5, T_cam_imu.tz: -0.11, gravity.x: 0.05}
truth: {}
