// Projection uncertainty as mrcal defines it (mrcal 2.2, mrcal.projection_uncertainty(); see
// http://mrcal.secretsauce.net/uncertainty.html):
//
// For a pixel q0 of a grid over the image: unproject q0 to the unit ray v (camera frame), the point
//   p_cam = range * v          (range = distance from the camera centre in m, along the ray; as mrcal's
//                               `distance * unproject(q, normalize=True)`),
// or, at infinity, the direction v alone. The calibration's parameter estimate b has covariance Var(b); the
// re-projected pixel q(b) = project(intrinsics(b), p_cam(b)) has, to first order,
//   Var(q) = (dq/db) Var(b) (dq/db)^T         (2x2, px^2),
// and the reported figure is mrcal's default summary `what='worstdirection-stdev'`:
//   sigma_q = sqrt(largest eigenvalue of Var(q)) = sqrt((a+c)/2 + sqrt((a-c)^2/4 + b^2)),  Var(q) = [a b; b c].
// (`rms-stdev` = sqrt(trace/2) is written beside it.)
//
// What b contains is up to the caller (the PixelCovarianceFn): the intrinsics alone (p_cam fixed in the camera
// frame; IntrinsicsOnlyCovariance), or, as mrcal does, the intrinsics and every board pose, with p_cam mapped
// through the mean of the board-pose perturbations (camera_only: static_problems.cc).
//
// Grid: nx x ny pixels u = linspace(0, width - 1, nx), v = linspace(0, height - 1, ny) (mrcal.sample_imager's
// layout; pixel centre convention (0,0) = centre of the upper-left pixel); the centre is evaluated separately
// at ((width - 1) / 2, (height - 1) / 2).
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "rigcal/io/result.h"
#include "rigcal/models/camera.h"

namespace rigcal {

struct ProjectionUncertaintyOptions {
  double range_m = std::numeric_limits<double>::infinity();  // m along the ray; infinity: direction only
  int grid_width = 16;                                       // nx >= 2
  int grid_height = 12;                                      // ny >= 2
};

struct ProjectionUncertaintyGrid {
  double range_m = 0;
  int nx = 0, ny = 0;
  int width = 0, height = 0;                 // image size, px
  std::vector<Eigen::Vector2d> q;            // grid pixels, row-major (v outer, u inner), px
  std::vector<double> worst;                 // worst-direction stdev per grid pixel, px
  std::vector<double> rms;                   // sqrt(trace / 2) per grid pixel, px
  std::vector<bool> valid;                   // false where q could not be unprojected
  double centre = 0, mean = 0, max = 0;      // worst-direction stdev at the centre; mean and max over the grid, px
  std::string covariance;                    // which covariance was propagated (stated in result.yaml)
};

// Var(q) (px^2) of the re-projection of p_cam (m, camera frame; with at_infinity, a unit direction whose
// translation-dependence is dropped) through the calibration's uncertain parameters.
using PixelCovarianceFn = std::function<Eigen::Matrix2d(const Eigen::Vector3d& p_cam, bool at_infinity)>;

// sqrt of the larger eigenvalue of a 2x2 covariance (mrcal.worst_direction_stdev).
double WorstDirectionStdev(const Eigen::Matrix2d& cov);

// dq/d(intrinsics) (2x9, models/camera.h layout) and dq/dp_cam (2x3) at p_cam; false when p_cam is behind the
// camera. By forward-mode automatic differentiation of Project().
bool ProjectionJacobians(LensModel lens, const double* intr, const Eigen::Vector3d& p_cam,
                         Eigen::Matrix<double, 2, 9>* dq_dintr, Eigen::Matrix<double, 2, 3>* dq_dp);

// Unit ray v (camera frame, z > 0) with Project(intr, v) = q: Newton iterations on the normalised image
// coordinates, started at the undistorted guess. False when it does not converge to 1e-10 px.
bool Unproject(LensModel lens, const double* intr, const Eigen::Vector2d& q, Eigen::Vector3d* ray);

// The grid over a width x height image; `covariance` describes Var(b) for result.yaml.
ProjectionUncertaintyGrid ComputeProjectionUncertainty(LensModel lens, const double* intr, int width, int height,
                                                       const ProjectionUncertaintyOptions& o,
                                                       const PixelCovarianceFn& var_q, const std::string& covariance);

// Var(q) from the covariance of the intrinsics alone: Var(q) = J Cov J^T with J = dq/d(intrinsics)[:, free].
// `names` are the covariance's rows as in result.yaml (camera.fx, ...); rows that are not intrinsics are ignored
// (so a joint result's whole covariance can be passed). Intrinsics not listed are treated as exact.
// prefix: camera k's names (CameraPrefix: "camK." for camK.camera.fx, ...; "" for camera 0).
PixelCovarianceFn IntrinsicsOnlyCovariance(LensModel lens, const double* intr, const std::vector<std::string>& names,
                                           const Eigen::MatrixXd& cov, const std::string& prefix = "");

// Convenience for a solved result (joint or static): reads camera.* values from r.estimates and the covariance
// rows of the intrinsics, and computes the grid with IntrinsicsOnlyCovariance. Throws std::invalid_argument when
// the result has no camera.
// With `prefix` ("camK.") camera k's camK.camera.* of a result with several cameras.
ProjectionUncertaintyGrid ProjectionUncertaintyOfResult(const Result& r, LensModel lens, int width, int height,
                                                        const ProjectionUncertaintyOptions& o,
                                                        const std::string& prefix = "");

// result.yaml section `projection_uncertainty:` (range, grid size, centre, mean, worst, unit, covariance, and
// the file name of the grid) -- put it in Result::extra["projection_uncertainty"].
YAML::Node ProjectionUncertaintySummary(const ProjectionUncertaintyGrid& g, const std::string& grid_file);

// The grid as CSV: `#u [px],v [px],worst_stdev [px],rms_stdev [px]` (%.17g; invalid pixels written as nan).
void WriteProjectionUncertaintyCsv(const ProjectionUncertaintyGrid& g, const std::string& path);

// Name of the grid file beside result.yaml (camera 0), and its result.yaml section; camera k >= 1 of a result with
// several cameras: projection_uncertainty_camK.csv and section projection_uncertainty_camK.
constexpr const char* kProjectionUncertaintyFile = "projection_uncertainty.csv";
std::string ProjectionUncertaintyFile(int camera);
std::string ProjectionUncertaintySection(int camera);

// For `rigcal solve`: for each projection-uncertainty section of the result (Result::extra
// ["projection_uncertainty"] and ["projection_uncertainty_camK"], with ["grid_rows"] a list of [u, v, worst, rms]
// rows put there by the solver), writes the grid to DIR/<its file> and removes the list from the result (the
// summary stays). No-op otherwise.
void MoveProjectionUncertaintyGridToFile(Result* r, const std::string& dir);

// The pixel covariance Var(q) as mrcal 2.2 computes it for a camera at the reference (camera_only): the state b = [intrinsics (free
// entries), board poses T_cam_target_i (left tangent [phi_i, dp_i])], Var(b) = sigma^2 H^-1 (H = J^T J of the
// pixel residuals, no regularisation), and the query point p_cam is mapped into every board frame with the
// estimate, p_i = T_i^-1 p_cam, and back through the perturbed poses and averaged ("mean frames"):
//   p_cam(b) = (1/N) sum_i T_i(b) p_i,  dp_cam/d[phi_i, dp_i] = (1/N) [-[p_cam - p_cam_target_i]_x, I]
// (at infinity only rotations act on the direction v: (1/N) [-[v]_x, 0]). With F = dq/db = [F_g, F_1 .. F_N]:
//   Y_i = H_ii^-1 F_i^T,  rhs = F_g^T - sum_i H_gi Y_i,  Var(q) = sigma^2 (rhs^T S^-1 rhs + sum_i F_i Y_i),
// the block elimination of F H^-1 F^T with S the Schur complement (S^-1 = cov / sigma^2 as computed).
// free: the intrinsics entries estimated (cov_g's order), h_ll / h_gl: per board pose its 6x6 information block and
// its (free intrinsics x 6) coupling, p_ct: the board origins in the camera frame, sigma2_scale: the factor that
// turns S^-1 into cov_g (cov_g = sigma2_scale S^-1). cov_g and h_gl may go on past the free intrinsics with
// calibration entries the projection does not depend on (camera_only's board warp: F_g = 0 there), which still
// couple the intrinsics to the board poses through S^-1 and h_gl.
PixelCovarianceFn MeanFramesCovariance(LensModel lens, const double* intr, const std::vector<int>& free,
                                       const Eigen::MatrixXd& cov_g,
                                       const std::vector<Eigen::Matrix<double, 6, 6>>& h_ll,
                                       const std::vector<Eigen::MatrixXd>& h_gl,
                                       const std::vector<Eigen::Vector3d>& p_ct, double sigma2_scale);

// The grid as the YAML list Result::extra["projection_uncertainty"]["grid_rows"] expects.
YAML::Node ProjectionUncertaintyGridNode(const ProjectionUncertaintyGrid& g);

}  // namespace rigcal
