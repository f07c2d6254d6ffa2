format: rigcal-joint-1
sensors:
  camera: true
  imu: true
  robot: true
blocks:
  camera.intrinsics: estimate
  T_tool_cam: estimate
  T_base_target: estimate
  T_cam_imu.rotation: estimate
  T_cam_imu.translation: estimate
  imu.accel.M: estimate
  imu.accel.bias: estimate
  imu.gyro.M: estimate
  imu.gyro.bias: estimate
  gravity: estimate
  clock.offset: estimate
  clock.drift: fixed
  clock.camera_latency: fixed
fixed_intrinsics: []
trajectory:
  knot_spacing: 0.04
losses:
  camera: {type: huber, scale: 3.0}
  gyro: {type: huber, scale: 5.0}
  accel: {type: huber, scale: 5.0}
  robot: {type: none, scale: 5.0}
noise: {}
init:
  clock_window: 60.0
  clock_center: 0.0
  clock_rate: 100.0
  max_images: 40
  hand_eye_images: 60
  min_rotation_deg: 5.0
solver:
  max_iterations: 60
  threads: 2
  function_tolerance: 1.0e-10
  gradient_tolerance: 1.0e-12
  parameter_tolerance: 1.0e-10
  max_segment_rounds: 4
degenerate:
  action: fix
  prior_scale: 1.0
  ratio: 1.0e-6
  weak_factor: 3.0
covariance:
  unobservable_ratio: 1.0e-10
