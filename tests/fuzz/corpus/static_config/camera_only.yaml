format: rigcal-camera-only-1
fixed_intrinsics: [k3]
loss: {type: none, scale: 3.0}
noise:
  estimate_from_residuals: true
projection_uncertainty: {enabled: true, range: infinity, grid: [16, 12]}
init:
  max_images: 60
solver:
  max_iterations: 200
  threads: 2
  function_tolerance: 1.0e-14
  gradient_tolerance: 1.0e-14
  parameter_tolerance: 1.0e-12
