format: rigcal-result-1
method: joint
dataset: ../data/problem.yaml
estimates:
  - {name: camera.fx, value: 600.5, sigma: 0.04, unit: px}
  - {name: camera.fy, value: 601, sigma: 0.04, unit: px}
  - {name: camera.cx, value: 320, sigma: 0.1, unit: px}
  - {name: camera.cy, value: 240, sigma: 0.1, unit: px}
  - {name: camera.k1, value: 0.01, sigma: 0.001, unit: ""}
  - {name: camera.k2, value: -0.002, sigma: null, unit: ""}
  - {name: T_cam_imu.tx, value: 0.01, sigma: 0.0002, unit: m}
  - {name: T_cam_imu.rx, value: 0.01, sigma: 0.00003, unit: rad}
  - {name: clock.offset, value: 3.41702, sigma: 0.00002, unit: s}
covariance: {names: [camera.fx, camera.fy], matrix: [[0.0016, 0.0001], [0.0001, 0.0016]]}
