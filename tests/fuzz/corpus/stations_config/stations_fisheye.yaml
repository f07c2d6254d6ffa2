# rigcal simulate: robot stations with images of an eye-in-hand rig whose camera has a fisheye lens: the
# equidistant (Kannala-Brandt) model as OpenCV's fisheye module and Kalibr's pinhole-equi define it,
#   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),  u = fx theta_d x / r + cx, ...
# with a 153 deg horizontal field of view (half-width 640 px / fx 480 px = 1.33 rad). The board is seen close and
# far off the axis (corners up to 78 deg), so the wide-angle part of the lens is measured. k4 is 0 in the truth: a
# k4 of -0.001 moves the edge by 8 px, but over this field of view k3 theta^7 (with k1, k2) reproduces k4 theta^9 to
# within 0.9 in chi-square, so the lens selection (BIC) rightly holds k4 and k3 absorbs it: the projection is right,
# the coefficients are not the truth's, and a test of them against the truth would test the basis, not the solver.
# Solve: rigcal solve DIR/problem.yaml (hand_eye, configs/hand_eye.yaml). Poses as [tx, ty, tz, rx, ry, rz].
format: rigcal-sim-stations-1
name: stations_fisheye
seed: 2
rig: eye_in_hand
stations: 40
camera:
  model: equidistant
  width: 1280
  height: 960
  intrinsics: [480, 481, 642, 478, 0.02, -0.01, 0.003, 0.0]   # fx fy cx cy (px) k1 k2 k3 k4 (k4 = 0: see below)
  corner_px: 0.3
target: {cols: 10, rows: 8, square: 0.04}   # inner corners, m
T_tool_cam: [0.05, -0.03, 0.04, 0.01, 0.02, 1.57]
T_base_target: [0.5, 0.1, 0.02, 3.0, 0.1, 0.05]
robot_noise: {rotation_rad: 0.0035, position_m: 0.002}
views: {distance: 0.4, distance_spread: 0.1, spread_x: 0.75, spread_y: 0.5, tilt: 0.6}   # corners up to 78 deg off the axis
