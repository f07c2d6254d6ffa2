target:
  z_from_marks: false
camera:
  max_images: 40
  min_corners: 12
  estimate_k3: false
  max_iterations: 100
  epsilon: 1.0e-12
hand_eye:
  method: seed_average
  max_images: 0
  max_hand_eye_images: 60
  max_robot_gap: 0.1
imu_axes:
  rule: seed_rule
  tolerance: 0.01
  nominal_r_tool_imu: [0.0, 0.0, 0.0]
  trim: 1.0
lever_arm:
  mode: co_located
  p_cam_imu: [0.0, 0.0, 0.0]
  sigma: null
clock:
  filter_order: 4
  cutoff: 1.0
  axis: projection
  threshold:
    mode: relative
    fraction: 0.2
    absolute: 0.1
  baseline: 0.5
  min_quiet: 1.0
  min_lobe: 0.25
