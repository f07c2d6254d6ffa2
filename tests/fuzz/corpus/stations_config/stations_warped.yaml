# rigcal simulate: robot stations with images of an eye-in-hand rig whose board is not flat: it sags by 1.5 mm along
# its x axis and rises by 1.0 mm along its y axis in the middle against its edges (mrcal's board warp,
# z = w_x (1 - x_r^2) + w_y (1 - y_r^2) over the board, x_r, y_r in [-1, 1]; the size found on EuRoC's AprilGrid).
# The dataset's target is the flat design, as a printed board's file would be; ground_truth.yaml has the warp as
# target.warp_x, target.warp_y (m). Solve: rigcal solve DIR/problem.yaml --config configs/camera_only.yaml (the
# shipped target_warp: auto). Poses as [tx, ty, tz, rx, ry, rz].
format: rigcal-sim-stations-1
name: stations_warped
seed: 4
rig: eye_in_hand
stations: 30
camera:
  model: pinhole-radtan
  width: 1280
  height: 960
  intrinsics: [800, 805, 640, 480, -0.2, 0.05, 0.001, -0.0005, 0.0]   # fx fy cx cy (px) k1 k2 p1 p2 k3
  corner_px: 0.2
target: {cols: 10, rows: 8, square: 0.04, warp: [0.0015, -0.001]}   # inner corners, m; warp m
T_tool_cam: [0.05, -0.03, 0.04, 0.01, 0.02, 1.57]
T_base_target: [0.5, 0.1, 0.02, 3.0, 0.1, 0.05]
robot_noise: {rotation_rad: 0.0035, position_m: 0.002}
views: {distance: 0.8, distance_spread: 0.2, spread_x: 0.15, spread_y: 0.1, tilt: 0.5}
