format: rigcal-pose-only-1
clock:
  drift: fixed
trajectory:
  knot_spacing: 0.0
loss: {type: none, scale: 3.0}
noise:
  model: per_axis
  estimate_from_residuals: true
  rotation_rad: 1.0e-3
  position_m: 1.0e-3
covariance:
  method: white
  hac_lag_s: 1.0
  block_jackknife_s: 4.0
init:
  clock_window: 60.0
  clock_center: 0.0
  clock_rate: 100.0
  speed_baseline: 0.2
  hand_eye_pairs: 60
  min_rotation_deg: 5.0
solver:
  max_iterations: 100
  threads: 2
  function_tolerance: 1.0e-12
  gradient_tolerance: 1.0e-12
  parameter_tolerance: 1.0e-10
