format: rigcal-joint-1
rig: camera_imu
sensors:
  camera: true
  imu: true
  robot: false
blocks:
  camera.intrinsics: estimate
  T_cam_imu.rotation: estimate
  T_cam_imu.translation: estimate
  imu.accel.M: fixed
  imu.accel.bias: estimate
  imu.gyro.M: fixed
  imu.gyro.bias: estimate
  gravity: estimate
  clock.drift: fixed
  clock.camera_latency: estimate
fixed_intrinsics: [k3]
trajectory:
  knot_spacing: 0.02
losses:
  camera: {type: huber, scale: 3.0}
  gyro: {type: huber, scale: 5.0}
  accel: {type: huber, scale: 5.0}
noise: {}
init:
  clock_window: 0.5
  clock_rate: 100.0
  max_images: 40
solver:
  max_iterations: 60
  threads: 2
  function_tolerance: 1.0e-10
  gradient_tolerance: 1.0e-12
  parameter_tolerance: 1.0e-10
  max_segment_rounds: 4
