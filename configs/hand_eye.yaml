# rigcal hand-eye calibration at discrete robot stations (dataset robot.discrete: true): T_tool_cam,
# T_base_target and optionally the intrinsics from the corners of one image per station; image i is paired
# with the robot pose of the same stamp. By default the robot poses are measurements with an estimated noise and the
# intrinsics are the dataset's published ones when it carries them (camera.nominal_intrinsics), estimated otherwise.
# Several cameras (problem.yaml more_cameras:, e.g. a stereo head on the tool): the same keys; each camera is solved
# alone first, then together with T_cam0_camK (README, Several cameras). nominal.camera.intrinsics is camera 0's.
# rigcal solve problem.yaml --config configs/hand_eye.yaml --out DIR
format: rigcal-hand-eye-1

intrinsics: dataset               # dataset (held at the dataset's camera.nominal_intrinsics when it carries them,
                                  # estimated otherwise) | estimate | fixed (needs nominal.camera.intrinsics)
fixed_intrinsics: auto            # when estimated: k3 held at 0 or free as the data say (BIC; camera_only.yaml);
                                  # a list holds exactly those entries at their start value
target_warp: auto                 # the board bent as mrcal's board warp (target.warp_x, _y in m) or flat, as the
                                  # data say (BIC; camera_only.yaml) | estimate | none. On ViSP's 8 stations: warped
                                  # (0.19 mm), T_tool_cam 0.38 mm from ViSP's eMc against 0.54 mm flat

# Corner outliers rejected beyond threshold_sigmas robust sigmas, solved again until none is new (camera_only.yaml).
outliers: {reject: true, threshold_sigmas: 4.0, max_rounds: 10, scale: image}

# nominal:
#   camera.intrinsics: [607.5931, 607.5750, 323.4628, 243.2553, 0, 0, 0, 0, 0]   # fx fy cx cy k1 k2 p1 p2 k3

# robot_poses: exact (the stations' T_base_tool as constants) | estimated (a pose variable per station, measured
# with noise robot_noise; estimate_from_residuals: the pixel and robot noise as variance components, iterated).
# A real robot's stations disagree with the images by millimetres (ViSP's Franka: ~3 mm / 0.3 deg), which exact
# poses would push into the hand-eye (ViSP: 25 mm off with exact poses, 0.4 mm with estimated ones).
robot_poses: estimated
# robot_noise: {rotation_rad: 1.0e-3, position_m: 1.0e-3, estimate_from_residuals: true}   # start values

loss: {type: none, scale: 3.0}

noise:
  estimate_from_residuals: true   # a-posteriori sigma_px = sqrt(sum |e|^2 / (2 N - n))

init:
  max_images: 60


# Sigmas under errors correlated between images (README, Sigmas under errors correlated in time): the images are
# grouped in blocks of correlation_block s of their stamps (an image folder's images are 1 s apart: one image per
# block; a 20 Hz recording: 20 images), and a cluster-robust sandwich over the blocks measures how much the
# estimates vary; where a parameter's sandwich variance exceeds its reported one beyond chance (3 standard errors)
# the covariance becomes the larger of the two in every direction. Nothing moves when the errors are independent;
# what moved is in result.yaml time_correlation:. correlation_lags: blocks up to that many apart enter with Bartlett
# weights (Newey-West, as configs/camera_imu.yaml's check), for errors that persist over a stretch of a recording
# (or neighbouring images of a folder); 0: each block on its own.
covariance: {time_correlation: true, correlation_block: 1.0, correlation_lags: 4}   # s, blocks

solver:
  max_iterations: 200
  threads: 2
