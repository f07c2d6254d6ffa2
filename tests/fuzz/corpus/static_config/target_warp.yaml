format: rigcal-camera-only-1
target_warp: auto
fixed_intrinsics: auto
