format: rigcal-hand-eye-1
intrinsics: estimate
fixed_intrinsics: [k3]
robot_poses: exact
loss: {type: none, scale: 3.0}
noise:
  estimate_from_residuals: true
init:
  max_images: 60
solver:
  max_iterations: 200
  threads: 2
