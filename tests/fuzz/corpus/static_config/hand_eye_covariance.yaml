format: rigcal-hand-eye-1
intrinsics: dataset
robot_poses: estimated
covariance:
  time_correlation: false
  correlation_block: 2.5
