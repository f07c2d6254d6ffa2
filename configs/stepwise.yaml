# rigcal stepwise: the seed's step-by-step protocol (seed/calibration_protocol.md, section 3.6).
# Every key is optional (the values below are the built-in defaults); unknown keys are rejected.
# Steps run in the order 1 target, 2 Zhang, 6 clock, 3 camera-in-tool, 4 IMU axes, 5 lever arm
# (the clock offset is needed to find the robot pose of an image and the IMU data of a segment).

target:                  # step 1: target pose from the two calibration marks (x, y, yaw; level)
  z_from_marks: false    # false: tz = 0 (the sheet on the base's z = 0 floor); true: mean z of the marks

camera:                  # step 2: Zhang's method (cv::calibrateCamera (the overload with stdDeviationsIntrinsics; calibrateCameraExtended in OpenCV 3)), pinhole + k1 k2 p1 p2
  max_images: 40         # images given to calibrateCamera, spread evenly over time (0: all)
  min_corners: 12        # an image is used (here and in step 3) only with at least this many corners (>= 4)
  estimate_k3: false     # false: k3 fixed at 0 (Bouguet's toolbox default); true: estimated
  max_iterations: 100    # calibrateCamera's Levenberg-Marquardt iterations
  epsilon: 1.0e-12       # its stopping threshold

hand_eye:                # step 3: camera in the tool frame
  method: seed_average   # seed_average: T_tool_cam_i = T_base_tool(t_i)^-1 T_base_target T_cam_target_i^-1
                         #   averaged (chordal L2 rotation mean, translation mean), sigma = std / sqrt(n);
                         # calibrate_hand_eye: cv::calibrateHandEye (Park) on time-aligned pairs (no sigma)
  max_images: 0          # images averaged by seed_average, spread evenly (0: every image with a pose)
  max_hand_eye_images: 60  # stations for calibrate_hand_eye (all n (n - 1) / 2 pairs are used), >= 3
  max_robot_gap: 0.1     # s; an image whose bracketing robot poses are further apart is skipped

imu_axes:                # step 4: regression line of each single-axis excitation vs the excitation axis
  rule: seed_rule        # seed_rule: the seed's outcome, no correction (R_tool_imu = nominal); the angles are
                         #   reported against `tolerance`, with a warning beyond it;
                         # apply: always the fitted (Kabsch) rotation over the six directions;
                         # apply_beyond_tolerance: the fitted rotation only when some axis exceeds `tolerance`
  tolerance: 0.01        # |sin(angle)| ("within 1 %")
  nominal_r_tool_imu: [0.0, 0.0, 0.0]  # rad, rotation vector of the nominal R_tool_imu (housing axes = tool axes)
  trim: 1.0              # s cut at both ends of each axis segment

lever_arm:               # step 5
  mode: co_located       # co_located: the seed's assumption p_cam_imu = 0; measured: p_cam_imu below
  p_cam_imu: [0.0, 0.0, 0.0]  # m, IMU origin in the camera frame (used when mode is measured)
  sigma: null            # m per axis of the measured value (null: none stated)

clock:                   # step 6: clock offset from the time-sync sine (t_robot = t_pc + offset)
  filter_order: 4        # Butterworth order (1..12), applied forward and backward (zero phase)
  cutoff: 1.0            # Hz
  axis: projection       # projection: accelerometer projected on base x (the time_sync axis) in the IMU
                         #   frame at the first robot pose, nominal R_tool_imu; nearest_axis: the IMU axis
                         #   most aligned with it
  threshold:
    mode: relative       # relative: fraction * A (2 pi f)^2 (A, f of the time_sync segment); absolute
    fraction: 0.2        # of the expected peak acceleration
    absolute: 0.1        # m/s^2 (mode absolute)
  baseline: 0.5          # s at the start of the IMU record that give the still level (must be still)
  min_quiet: 1.0         # s below the threshold that end the sine (the pause after it is 2 s)
  min_lobe: 0.25         # s; excursions above the threshold shorter than this are ignored: the zero-phase
                         #   filter rings ahead of a fast onset (and after the end), ~11 % of the burst's peak
                         #   on the simulated ramped sine, which a 20 % threshold of A (2 pi f)^2 can catch
