# rigcal pose-only calibration: hand-eye (T_tool_cam), robot-world (T_base_target) and the robot-PC clock
# offset from robot poses (continuous, robot clock) and camera-from-target poses (PC clock, the dataset's
# target_poses), without corners or an IMU (model: include/rigcal/solver/pose_only.h).
#   rigcal solve problem.yaml --config configs/pose_only.yaml --out DIR
# Every key is optional except format; unknown keys are rejected. Units: m, rad, s.
format: rigcal-pose-only-1

clock:
  drift: fixed                    # estimate | fixed (at 0); t_robot = t_pc + offset + drift * t_pc

# nominal:                        # start values instead of the initialisation
#   clock.offset: 0.0             # s (DESIGN.md clock.offset); default: cross-correlation of angular speeds
#   T_tool_cam: [0, 0, 0, 0, 0, 0]      # [tx, ty, tz (m), rx, ry, rz (rad)]; both or neither
#   T_base_target: [0, 0, 0, 0, 0, 0]   # default: Shah (cv::calibrateRobotWorldHandEye)

trajectory:
  knot_spacing: 0.0               # s; 0 = twice the median robot sample period (the spline is held fixed)

# Robust loss on each camera pose's whitened 6-vector. Off by default: a target tracker's poses have no gross
# outliers in the data we have (ETH: largest residual ~4 sigma); huber with scale 3 for trackers that jump.
loss: {type: none, scale: 3.0}    # none | huber | cauchy, scale in sigmas

noise:
  model: per_axis                 # per_axis (3 rotation + 3 position sigmas, camera frame) | isotropic
  estimate_from_residuals: true   # sigma_k^2 = sum r_k^2 / (N - n/6), iterated; stated in result.yaml noise:
  rotation_rad: 1.0e-3            # rad: the configured sigma (start value when estimated)
  position_m: 1.0e-3              # m

covariance:
  method: block_jackknife         # white: (J^T J)^-1 | hac: Newey-West sandwich for time-correlated errors |
                                  # block_jackknife: delete one time block, re-solve; also covers errors that
                                  # depend on the trajectory (pose-dependent tracker/robot errors), which real
                                  # trackers have: on ETH's recording the white sigma is 3-10 times too small (its
                                  # halves differ by up to 21 white sigma, by at most 2.4 jackknife sigma)
  hac_lag_s: 1.0                  # s, Bartlett window of hac (white and hac sigmas are written to result.yaml)
  block_jackknife_s: 4.0          # s, block length of block_jackknife (longer than the residuals' correlation)

init:
  clock_window: 60.0              # s, search clock.offset within clock_center +- clock_window
  clock_center: 0.0               # s
  clock_rate: 100.0               # Hz, grid of the cross-correlation
  speed_baseline: 0.2             # s, camera angular speed from poses this far apart (differencing noise)
  hand_eye_pairs: 60              # pose pairs for Shah's method
  min_rotation_deg: 5.0           # between the kept pairs' tool orientations

solver:
  max_iterations: 100
  threads: 2
  function_tolerance: 1.0e-12
  gradient_tolerance: 1.0e-12
  parameter_tolerance: 1.0e-10
