# rigcal simulate: robot stations with images of an eye-in-hand STEREO head (two cameras on the tool, the
# checkerboard fixed in the cell), for the station problem with several cameras
# (rigcal solve DIR/problem.yaml --config configs/hand_eye.yaml). As configs/sim/stations_eye_in_hand.yaml, plus
# more_cameras: camera 1 and its pose in camera 0.
# Poses as [tx, ty, tz, rx, ry, rz] (m; rotation vector of R_a_b, rad); T_a_b maps b coordinates to a.
format: rigcal-sim-stations-1
name: stations_stereo
seed: 1
rig: eye_in_hand
stations: 20
camera: {width: 1280, height: 960, intrinsics: [800, 805, 640, 480, -0.2, 0.05, 0.001, -0.0005, 0.0], corner_px: 0.3}
more_cameras:                                      # camera 0's corner noise
  - width: 1280
    height: 960
    intrinsics: [790, 792, 650, 470, -0.18, 0.04, -0.0008, 0.0004, 0.0]
    T_cam0_cam: [0.12, 0.002, -0.001, 0.01, -0.03, 0.02]   # camera 1 in camera 0: a 12 cm baseline along x
target: {cols: 10, rows: 8, square: 0.04}   # inner corners, m
T_tool_cam: [0.05, -0.03, 0.04, 0.01, 0.02, 1.57]   # camera 0 on the flange
T_base_target: [0.5, 0.1, 0.02, 3.0, 0.1, 0.05]   # the board in the robot base
robot_noise: {rotation_rad: 0.0035, position_m: 0.002}   # the controller's reported pose, per axis
views: {distance: 0.8, distance_spread: 0.2, spread_x: 0.15, spread_y: 0.1, tilt: 0.5}   # the board in camera 0
