# rigcal camera-only calibration: intrinsics + one target pose per image, from target corners
# (rigcal solve problem.yaml --config configs/camera_only.yaml --out DIR). No robot, no IMU, no trajectory.
# Every key is optional except format; unknown keys are rejected. Units: px, m, rad.
format: rigcal-camera-only-1

# The lens model is the dataset's camera.model (pinhole-radtan: fx fy cx cy k1 k2 p1 p2 k3;
# equidistant: fx fy cx cy k1 k2 k3 k4). No skew.
# fixed_intrinsics: auto lets the data choose k3 (equidistant: k4): the model with it free against the model with it
# held at 0, on the same corners, by BIC (sum |e|^2 / sigma^2 + parameters * ln(rows)); the choice and both
# criteria in result.yaml lens_selection:. A list instead holds exactly those entries at their start value
# (distortion entries at 0 unless nominal.camera.intrinsics gives them), e.g. [k3] for the Bouguet toolbox's and
# OpenCV's default model (configs/camera_only_bouguet.yaml).
fixed_intrinsics: auto

# The target's flatness. estimate: a planar target bent as mrcal's board warp (calobject_warp) bends it, a
# paraboloid along each of its axes, z = warp_x (1 - x_r^2) + warp_y (1 - y_r^2), x_r, y_r in [-1, 1] over the
# target's extent (m; z along the target's z = x cross y), estimated with the intrinsics: target.warp_x and
# target.warp_y in result.yaml. none: the target taken as flat. auto: the warped model against the flat one on the
# same corners by BIC (as fixed_intrinsics: auto), the choice and both criteria in result.yaml warp_selection:
# (several cameras: in the joint solve of all of them). A printed board is rarely flat to a tenth of a millimetre:
# on EuRoC's AprilGrid the warp is 0.5 / 1.0 mm and taking it into account brings the stereo rotation from 0.13 to
# 0.05 deg of EuRoC's (README, Board warp).
target_warp: auto

# The target's points. estimate: each point of a planar target seen 40 times or more (inlier corners, all cameras)
# gets an offset in the target's plane (m), estimated with everything else; the refined target keeps the nominal
# one's position, orientation and mean scale (its printed size sets the rig's scale). The refined points are written
# to target_points_refined.csv (the points file's columns: reusable as problem.yaml's target points_file), the
# offsets and their sigmas to target_point_offsets.csv, the summary to result.yaml target_refinement:. none: the
# points as given. auto: the refined model against the given one on the same corners by BIC, after the warp's
# choice. A printed target is rarely right to a tenth of a millimetre: on EuRoC's AprilGrid every tag's corners sit
# about 0.5 mm inside its nominal 88 mm square, the corners' RMS falls from 0.31 to 0.21 px and the stereo
# translation comes from 1.34 to 0.84 mm of EuRoC's (README, Refined target points). With one camera the result is
# that camera's own solve whenever the points stay as given.
target_points: auto

# Corner outliers (a bad detection, a corner on the wrong square): after a solve, sigma_robust = median(|e|) /
# sqrt(2 ln 2) (px per coordinate), every corner with |e| > threshold_sigmas * sigma_robust rejected and the problem
# solved again, until none is new (at most max_rounds). Listed in result.yaml outliers: (stamp, corner id, du, dv).
# scale: image judges each image of >= 8 corners against its own spread when that is larger (at most 4 x
# sigma_robust): the blurred frames of a moving camera scatter twice as widely and are not truncated; all: one scale.
outliers: {reject: true, threshold_sigmas: 4.0, max_rounds: 10, scale: image}

# nominal:
#   camera.intrinsics: [600, 600, 320, 240, 0, 0, 0, 0, 0]   # start value; default: Zhang's method

loss: {type: none, scale: 3.0}    # per corner: none | huber | cauchy, scale in sigmas

noise:
  # corner_px: 0.5                # px; default the dataset's noise.corner_px
  estimate_from_residuals: true   # sigma_px = sqrt(sum |e|^2 / (2 N - n)) (stated in result.yaml noise:)


# Sigmas under errors correlated between images (README, Sigmas under errors correlated in time): the images are
# grouped in blocks of correlation_block s of their stamps (an image folder's images are 1 s apart: one image per
# block; a 20 Hz recording: 20 images), and a cluster-robust sandwich over the blocks measures how much the
# estimates vary; where a parameter's sandwich variance exceeds its reported one beyond chance (3 standard errors)
# the covariance becomes the larger of the two in every direction. Nothing moves when the errors are independent;
# what moved is in result.yaml time_correlation:. correlation_lags: blocks up to that many apart enter with Bartlett
# weights (Newey-West, as configs/camera_imu.yaml's check), for errors that persist over a stretch of a recording
# (or neighbouring images of a folder); 0: each block on its own.
covariance: {time_correlation: true, correlation_block: 1.0, correlation_lags: 4}   # s, blocks

# Projection uncertainty (mrcal's definition, mean-frames propagation through the board poses): worst-direction
# stdev of the re-projected pixel on a grid; summary in result.yaml projection_uncertainty:, the grid in
# DIR/projection_uncertainty.csv.
projection_uncertainty: {enabled: true, range: infinity, grid: [16, 12]}   # range: m along the ray, or infinity

init:
  max_images: 60                  # images for Zhang's method (spread over the set)

solver:
  max_iterations: 200
  threads: 2
  function_tolerance: 1.0e-14
  gradient_tolerance: 1.0e-14
  parameter_tolerance: 1.0e-12
