# rigcal simulate: robot stations with images of an eye-to-hand rig (the camera fixed in the cell, the checkerboard
# on the tool), for the station problem (rigcal solve DIR/problem.yaml --config configs/hand_eye.yaml).
# Poses as [tx, ty, tz, rx, ry, rz] (m; rotation vector of R_a_b, rad); T_a_b maps b coordinates to a.
format: rigcal-sim-stations-1
name: stations_eye_to_hand
seed: 1
rig: eye_to_hand
stations: 20
camera: {width: 1280, height: 960, intrinsics: [800, 805, 640, 480, -0.2, 0.05, 0.001, -0.0005, 0.0], corner_px: 0.3}
target: {cols: 10, rows: 8, square: 0.04}   # inner corners, m
T_base_cam: [0.9, -0.4, 1.1, 2.2, 0.3, -0.2]      # the camera in the robot base
T_tool_target: [0.02, 0.03, 0.09, 0.05, -0.1, 0.7]  # the board on the flange
robot_noise: {rotation_rad: 0.0035, position_m: 0.002}   # the controller's reported pose, per axis
views: {distance: 0.8, distance_spread: 0.2, spread_x: 0.15, spread_y: 0.1, tilt: 0.5}   # the board in the camera
