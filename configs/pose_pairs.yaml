# rigcal hand-eye from pose pairs at robot stations (rigcal solve problem.yaml --config configs/pose_pairs.yaml
# --out DIR): the robot's pose and the camera's pose of the target at each station, as MoveIt Calibration and
# easy_handeye record them (`rigcal import moveit FILE --rig eye_to_hand|eye_in_hand`). The dataset's `rig:` says
# which transforms are estimated: eye_in_hand T_tool_cam and T_base_target, eye_to_hand T_base_cam (the camera in
# the robot base) and T_tool_target. Residual per station: the camera's target pose, 3 rotation + 3 position
# components in the camera frame. Units: SI (m, rad). Every key is optional except format.
format: rigcal-pose-pairs-1

loss: {type: none, scale: 3.0}    # none | huber | cauchy on the whitened 6-vector (scale in sigmas)

noise:
  model: per_axis                 # per_axis (3 rotation + 3 position sigmas) | isotropic (one of each)
  estimate_from_residuals: true   # a-posteriori sigmas (iterated); false: the figures below
  rotation_rad: 1.0e-3            # start values
  position_m: 1.0e-3

solver:
  max_iterations: 100
  threads: 2
