format: rigcal-hand-eye-1
target_warp: estimate
robot_poses: estimated
