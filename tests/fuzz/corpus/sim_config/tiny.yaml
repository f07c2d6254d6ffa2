seed: 1
name: seed_protocol_tiny
motion: full
rates:
  camera: 30
  imu: 200
  robot: 100
logging:
  pc_lead: 1.5
  pc_tail: 1.0
trajectory:
  ramp: 1.0
  home_height: 0.6
  time_sync:
    amplitude: 0.2
    frequency: 0.25
    cycles: 1
    still: 2.0
  axes:
    translation_amplitude: 0.2
    rotation_amplitude: 0.2
    frequency: 0.25
    duration: 4
    gap: 1.0
  experiment:
    duration: 10
    translation_amplitude: 0.12
    rotation_amplitude: 0.3
    max_frequency: 0.6
camera:
  model: pinhole-radtan
  width: 1280
  height: 1024
  fx: 650.0
  fy: 648.0
  cx: 641.3
  cy: 508.7
  distortion: [-0.12, 0.08, 0.0004, -0.0003, -0.02]
  corner_noise: 0.3
  min_corners: 8
target:
  rows: 6
  cols: 9
  square: 0.06
imu:
  gyro_noise_density: 1.7e-4
  accel_noise_density: 2.0e-3
  gyro_bias_random_walk: 0.0
  accel_bias_random_walk: 0.0
  accel_M: [1.002, 0.0012, 0.997, -0.0021, 0.0016, 1.0015]
  gyro_M: [0.9985, 0.0021, -0.0012, -0.0017, 1.0027, 0.0009, 0.0019, -0.0011, 0.9968]
  accel_bias: [0.045, -0.031, 0.078]
  gyro_bias: [0.0021, -0.0013, 0.0017]
gravity:
  magnitude: 9.81
  tilt: [0.0021, -0.0014]
T_tool_cam:
  translation: [0.021, -0.034, 0.052]
  rotation: [0.021, -0.016, 0.035]
T_base_target:
  translation: [0.6, 0.05, 0.004]
  rotation: [0.0043, -0.0031, 0.4363]
T_cam_imu:
  translation: [0.003, -0.002, 0.12]
  rotation: [0.017, -0.011, 0.026]
clock:
  offset: -3.7
  drift: 0.0
  camera_latency: 0.0
robot:
  position_noise: 1.0e-4
  rotation_noise: 1.0e-4
marks:
  sigma: 0.01
  points:
    - {name: A, point_in_target: [-0.06, -0.06, 0.0]}
    - {name: B, point_in_target: [0.54, -0.06, 0.0]}
outliers:
  corner_fraction: 0.0
  corner_min_px: 20
  corner_max_px: 60
  imu_fraction: 0.0
  gyro_spike: 0.5
  accel_spike: 5.0
truth: {}
