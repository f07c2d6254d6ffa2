# rigcal simulate: an eye-to-hand rig in continuous motion (rigcal solve DIR/problem.yaml, shipped configs/joint.yaml).
# The camera is fixed in the cell looking at the robot; the checkerboard and the IMU ride on the tool. The robot
# program is the tiny seed experiment's (time-sync sine, six single-axis excitations of one cycle, 10 s of 6-dof
# motion), about the tool's home pose, which puts the board's centre home_height in front of the camera on its axis.
# Poses as translation [m] and rotation vector [rad] of R_a_b; T_a_b maps b coordinates to a.
seed: 1                       # random seed (rigcal simulate --seed N overrides it)
name: eye_to_hand_tiny       # dataset name (problem.yaml `name`)
rig: eye_to_hand              # eye_in_hand (default) | eye_to_hand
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
  home_height: 0.8            # m, the board centre in front of the camera at rest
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

target:                       # checkerboard on the tool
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

T_base_cam:                   # the camera in the robot base: 1.3 m in front of it, looking back along -x
  translation: [1.3, 0.1, 0.55]         # m
  rotation: [-1.1885, -1.1946, 1.2490]  # rad (camera z = base -x, camera y = base -z, tilted about 2 deg)
T_tool_target:                # the board on the flange: its centre 10 cm out along tool z
  translation: [-0.1384, -0.2464, 0.0843]   # m
  rotation: [0.03, -0.05, 0.5]              # rad
T_target_imu:                 # IMU behind the board (board z points away from the camera)
  translation: [0.20, 0.12, 0.03]       # m
  rotation: [0.2, -0.1, 1.4]            # rad

clock:                        # t_robot = (1 + drift) t_pc + offset; camera exposure at t_cam_stamp - camera_latency
  offset: -3.7                # s (PC stamps positive: the robot's t = 0 is PC time 3.7 s)
  drift: 0.0                  # 1
  camera_latency: 0.0         # s

robot:                        # pose noise of the controller's reports: p + n, Exp(n_r) R
  position_noise: 1.0e-4      # m, std per axis
  rotation_noise: 1.0e-4      # rad, std per axis

outliers:
  corner_fraction: 0.0        # fraction of corners replaced by gross outliers
  corner_min_px: 20           # px, outlier displacement from the true corner, at least
  corner_max_px: 60           # px, at most
  imu_fraction: 0.0           # fraction of IMU samples with a spike
  gyro_spike: 0.5             # rad/s, spike on each gyro axis (random sign)
  accel_spike: 5.0            # m/s^2, spike on each accelerometer axis (random sign)

# Overrides of ground-truth scalars by their DESIGN.md names, applied last, e.g.
#   truth: {clock.offset: -2.5, T_target_imu.tz: 0.04, gravity.x: 0.05}
truth: {}
