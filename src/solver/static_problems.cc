// Static-pose problems: camera_only and hand_eye (conventions in rigcal/solver/static_problems.h), built on the
// problem layer (include/rigcal/problem/): one block table, the block-diagonal Schur elimination of the per-image
// board poses or per-station robot poses, the one observability path, result builder and convergence policy.
// What the layer does not have stays here, with its reason: the variance components of robot_poses: estimated
// (hand_eye's noise figures are unknown and three groups of measurements must be weighed against each other) and
// mrcal's mean-frames projection uncertainty (camera_only: the comparison with mrcal needs mrcal's propagation
// through the board poses, not the intrinsics-only figure).
#include "rigcal/solver/static_problems.h"

#include <ceres/ceres.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <utility>
#include <memory>

#include "rigcal/core/error.h"
#include "rigcal/core/pose.h"
#include "rigcal/core/progress.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/models/camera.h"
#include "rigcal/problem/common.h"
#include "rigcal/problem/convergence.h"
#include "rigcal/problem/information.h"
#include "rigcal/problem/observability.h"
#include "rigcal/problem/outliers.h"
#include "rigcal/problem/problem.h"
#include "rigcal/problem/result_builder.h"
#include "rigcal/residuals/camera_from_target.h"
#include "rigcal/residuals/station_residual.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/init.h"
#include "rigcal/solver/joint_config.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "rigcal/solver/solver_options.h"

namespace rigcal {

namespace {

constexpr const char* kCameraOnlyFormat = "rigcal-camera-only-1";
constexpr const char* kHandEyeFormat = "rigcal-hand-eye-1";
// A direction of the scaled marginal information below this fraction of the largest eigenvalue is one the data
// cannot determine (the threshold at which the static problems stopped with an error before they reported it).
constexpr double kUnobservableRatio = 1e-12;
// Iterations of OpenCV's refinement inside Zhang's initialisation (its default is 30).
constexpr int kZhangIterations = 5;

struct ImageData : TargetView {
  int index = -1;        // into Dataset::images
  std::vector<int> ids;  // corner ids, parallel to points / uv (the outlier rounds remove entries of all three)
};

bool Has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

// Problems with a 6-dof variable per image (the nuisance blocks, eliminated in the covariance): the board poses of
// camera_only, the station poses of hand_eye with robot_poses: estimated.
bool HasLocalPoses(const StaticConfig& c) { return c.kind == StaticKind::kCameraOnly || c.robot_poses_estimated; }

struct StaticState {
  LensModel lens = LensModel::kPinholeRadTan;
  double intr[9] = {0};
  std::vector<std::array<double, 4>> q;  // per image: q_cam_target (camera_only) or q_base_tool (hand_eye)
  std::vector<std::array<double, 3>> p;
  double q_tc[4] = {0, 0, 0, 1}, p_tc[3] = {0, 0, 0};
  double q_bg[4] = {0, 0, 0, 1}, p_bg[3] = {0, 0, 0};
  bool warped = false;  // camera_only with target_warp: estimate
  BoardWarp extent;     // the target's extent for the warp
  double warp[2] = {0, 0};  // target.warp_x, _y (m)
};

// The images used (>= 4 corners) and, for hand_eye, the robot station paired with each (same stamp).
struct StaticInput {
  std::vector<ImageData> ims;
  std::vector<Pose> stations;
  int skipped_few = 0;
};

StaticInput CollectImages(const Dataset& d, const StaticConfig& c, const char* method) {
  StaticInput in;
  std::map<int64_t, Pose> robot_at;
  if (c.kind == StaticKind::kHandEye) {
    if (!d.has_robot()) throw InputError(d.problem_file, "key robot", "hand_eye needs robot poses");
    if (!d.robot_discrete)
      throw InputError(d.problem_file, "key robot.discrete",
                       "hand_eye needs robot poses at stations (robot.discrete: true); continuous recordings are "
                       "solved by the joint calibrator");
    for (const auto& rp : d.robot) robot_at[rp.stamp_ns] = rp.T_base_tool;
  }
  for (int i = 0; i < static_cast<int>(d.images.size()); ++i) {
    const ImageObs& o = d.images[i];
    if (o.ids.size() < 4) {
      ++in.skipped_few;
      continue;
    }
    ImageData im;
    static_cast<TargetView&>(im) = ImageView(d, o);
    im.index = i;
    im.ids = o.ids;
    if (c.kind == StaticKind::kHandEye) {
      auto it = robot_at.find(o.stamp_ns);
      if (it == robot_at.end())
        throw InputError(d.problem_file, "image at stamp " + std::to_string(o.stamp_ns) + " ns",
                         "hand_eye: no robot pose with the same stamp (each image is paired with the robot station "
                         "of the same stamp)");
      in.stations.push_back(it->second);
    }
    in.ims.push_back(std::move(im));
  }
  if (in.ims.size() < 3)
    throw InputError(d.dir + "/" + d.camera.detections_file, "",
                     std::string(method) + ": needs at least 3 images with >= 4 corners, has " +
                         std::to_string(in.ims.size()));
  return in;
}

// Zhang's method (init.h) on the images with at least half of the most corners any image has (Bouguet's and
// OpenCV's sample sets have partial views), spread, up to init_max_images; OpenCV holds every fixed distortion
// entry at 0.
double ZhangInit(LensModel lens, const std::vector<ImageData>& ims, int width, int height, const StaticConfig& c,
                 double* intr, int* used) {
  ZhangOptions zo;
  zo.min_corner_fraction = 0.5;
  zo.max_images = std::max(3, c.init_max_images);
  zo.fixed = c.fixed_intrinsics;
  std::vector<size_t> counts;
  for (const auto& im : ims) counts.push_back(im.points.size());
  const std::vector<int> pick = ZhangImages(counts, zo);
  if (pick.size() < 3) throw SolveError("initialisation: fewer than 3 images show enough of the target for Zhang's method");
  std::vector<const TargetView*> views;
  for (int k : pick) views.push_back(&ims[k]);
  // OpenCV's own refinement stopped early: the solve refines every parameter anyway (on Bouguet's corners the
  // default 30 iterations were 80 % of camera_only's time).
  const double rms = ZhangIntrinsics(lens, views, width, height, zo.fixed, intr, kZhangIterations);
  *used = static_cast<int>(pick.size());
  if (!std::isfinite(rms) || !(intr[0] > 0)) throw SolveError("initialisation: Zhang's method returned no solution");
  return rms;
}

struct InitInfo {
  double zhang_rms = -1;
  int zhang_images = 0;
  int hand_eye_frames = 0;
};

// Intrinsics (nominal, or Zhang's method with the fixed distortion entries at 0), the per-image poses by solvePnP,
// and for hand_eye T_tool_cam / T_base_target by Shah's method on the stations.
InitInfo Initialise(const Dataset& d, const StaticConfig& c, const std::string& cfg, const StaticInput& in,
                    StaticState* s) {
  InitInfo info;
  const int n_intr = s->lens == LensModel::kEquidistant ? 8 : 9;
  if (c.nominal_intrinsics) {
    for (int k = 0; k < 9; ++k) s->intr[k] = (*c.nominal_intrinsics)[k];
  } else {
    for (const char* k : {"fx", "fy", "cx", "cy"})
      if (Has(c.fixed_intrinsics, k))
        throw InputError(cfg, "key fixed_intrinsics", std::string(k) + " is fixed but nominal.camera.intrinsics is not given");
    RequireZhangTarget(d.target.points, cfg);
    info.zhang_rms = ZhangInit(s->lens, in.ims, d.camera.width, d.camera.height, c, s->intr, &info.zhang_images);
    for (int k = 4; k < 9; ++k)
      if (k >= n_intr || Has(c.fixed_intrinsics, IntrinsicName(s->lens, k))) s->intr[k] = 0.0;
    if (!c.quiet)
      std::fprintf(stderr, "init: intrinsics by Zhang's method on %d images (RMS %.4f px): fx %.3f fy %.3f cx %.3f cy %.3f\n",
                   info.zhang_images, info.zhang_rms, s->intr[0], s->intr[1], s->intr[2], s->intr[3]);
  }
  const auto& ims = in.ims;
  std::vector<Pose> T_ct(ims.size());
  for (size_t i = 0; i < ims.size(); ++i)
    if (!PoseFromView(s->lens, s->intr, ims[i], &T_ct[i]))
      throw SolveError("initialisation: solvePnP failed on the image at stamp " +
                       std::to_string(d.images[ims[i].index].stamp_ns) + " ns");
  s->q.resize(ims.size());
  s->p.resize(ims.size());
  for (size_t i = 0; i < ims.size(); ++i) SetPose(T_ct[i], s->q[i].data(), s->p[i].data());
  if (c.kind == StaticKind::kHandEye) {
    Pose T_base_target, T_tool_cam;  // (Z, X: T_tool_target, T_base_cam for eye_to_hand)
    std::vector<Pose> chain;
    for (const Pose& T : in.stations) chain.push_back(c.rig.Station(T));
    RobotWorldHandEye(chain, T_ct, &T_base_target, &T_tool_cam);
    SetPose(T_base_target, s->q_bg, s->p_bg);
    SetPose(T_tool_cam, s->q_tc, s->p_tc);
    info.hand_eye_frames = static_cast<int>(ims.size());
    if (c.robot_poses_estimated)
      for (size_t i = 0; i < ims.size(); ++i) SetPose(in.stations[i], s->q[i].data(), s->p[i].data());
    if (!c.quiet)
      std::fprintf(stderr, "init: hand-eye / robot-world (Shah) on %d stations (%s): %s t = (%.4f %.4f %.4f) m\n",
                   info.hand_eye_frames, c.rig.name(), c.rig.x_name.c_str(), s->p_tc[0],
                   s->p_tc[1], s->p_tc[2]);
  }
  return info;
}

// The problem on the layer, weighted by 1 / sigma_px (and, with the robot poses estimated, the stations' robot
// residuals by sigma_rot (rad) and sigma_pos (m)). Nuisance blocks first: image / station i -> columns 6i .. 6i+5.
std::unique_ptr<Problem> BuildProblem(const StaticConfig& c, const StaticInput& in, double sigma_px, StaticState* s,
                                      double sigma_rot = 1.0, double sigma_pos = 1.0) {
  auto pb = std::make_unique<Problem>();
  const auto& ims = in.ims;
  if (HasLocalPoses(c))
    for (size_t i = 0; i < ims.size(); ++i) {
      pb->AddNuisance(c.kind == StaticKind::kCameraOnly ? "image_pose.rotation" : "station_pose.rotation",
                      s->q[i].data(), 4, ManifoldKind::kQuaternion);
      pb->AddNuisance(c.kind == StaticKind::kCameraOnly ? "image_pose.translation" : "station_pose.translation",
                      s->p[i].data(), 3, ManifoldKind::kVector);
    }
  std::vector<std::string> names;
  for (int k = 0; k < 9; ++k) names.push_back(std::string("camera.") + IntrinsicName(s->lens, k));
  ParamBlock& intr = pb->AddCalibration("camera.intrinsics", s->intr, 9, ManifoldKind::kVector, names);
  const int n_intr = s->lens == LensModel::kEquidistant ? 8 : 9;
  for (int k = 0; k < 9; ++k)
    if (!c.estimate_intrinsics || k >= n_intr || Has(c.fixed_intrinsics, IntrinsicName(s->lens, k)))
      pb->table().Fix(&intr, k);
  if (c.kind == StaticKind::kHandEye) {
    for (const std::string& pre : {c.rig.x_name, c.rig.z_name}) {
      const bool tc = pre == c.rig.x_name;
      const std::string p(pre);
      pb->AddCalibration(p + ".rotation", tc ? s->q_tc : s->q_bg, 4, ManifoldKind::kQuaternion,
                         {p + ".rx", p + ".ry", p + ".rz"});
      pb->AddCalibration(p + ".translation", tc ? s->p_tc : s->p_bg, 3, ManifoldKind::kVector,
                         {p + ".tx", p + ".ty", p + ".tz"});
    }
  }
  if (s->warped)
    pb->AddCalibration("target.warp", s->warp, 2, ManifoldKind::kVector, {"target.warp_x", "target.warp_y"});
  for (size_t i = 0; i < ims.size(); ++i) {
    const int idx = static_cast<int>(i);
    if (c.kind == StaticKind::kCameraOnly && s->warped) {
      TargetCorners tc = MakeTargetCorners(s->lens, ims[i].points, ims[i].uv, sigma_px, c.loss);
      tc.extent = s->extent;
      pb->AddResidual(WarpedBoardPoseResidual::Create(std::move(tc)), {s->q[i].data(), s->p[i].data(), s->intr, s->warp},
                      Family::kCorners, idx);
    } else if (c.kind == StaticKind::kCameraOnly) {
      pb->AddResidual(BoardPoseResidual::Create(s->lens, ims[i].points, ims[i].uv, sigma_px, c.loss),
                      {s->q[i].data(), s->p[i].data(), s->intr}, Family::kCorners, idx);
    } else if (s->warped) {
      TargetCorners tc = MakeTargetCorners(s->lens, ims[i].points, ims[i].uv, sigma_px, c.loss);
      tc.extent = s->extent;
      if (c.robot_poses_estimated)
        pb->AddResidual(WarpedMeasuredStationResidual::Create(std::move(tc), in.stations[i], sigma_rot, sigma_pos,
                                                              c.rig.eye_to_hand),
                        {s->q[i].data(), s->p[i].data(), s->q_tc, s->p_tc, s->q_bg, s->p_bg, s->intr, s->warp},
                        Family::kCorners, idx);
      else
        pb->AddResidual(WarpedStationResidual::Create(std::move(tc), c.rig.Station(in.stations[i])),
                        {s->q_tc, s->p_tc, s->q_bg, s->p_bg, s->intr, s->warp}, Family::kCorners, idx);
    } else if (c.robot_poses_estimated) {
      pb->AddResidual(MeasuredStationResidual::Create(s->lens, ims[i].points, ims[i].uv, in.stations[i], sigma_px,
                                                      sigma_rot, sigma_pos, c.loss, c.rig.eye_to_hand),
                      {s->q[i].data(), s->p[i].data(), s->q_tc, s->p_tc, s->q_bg, s->p_bg, s->intr},
                      Family::kCorners, idx);
    } else {
      pb->AddResidual(StationResidual::Create(s->lens, ims[i].points, ims[i].uv, c.rig.Station(in.stations[i]),
                                              sigma_px, c.loss),
                      {s->q_tc, s->p_tc, s->q_bg, s->p_bg, s->intr}, Family::kCorners, idx);
    }
  }
  pb->Finalize();
  return pb;
}

// The information of the calibration blocks with the per-image / per-station poses eliminated (6 x 6 blocks).
InformationOptions StaticInformationOptions(const StaticConfig& c, bool keep_blocks) {
  InformationOptions io;
  io.elimination = HasLocalPoses(c) ? Elimination::kBlockDiagonal : Elimination::kNone;
  io.block = 6;
  io.threads = 1;
  io.throw_on_failed_evaluation = true;
  io.keep_blocks = keep_blocks;
  return io;
}
Information StaticInformation(const Problem& pb, const StaticConfig& c, bool keep_blocks,
                              std::function<void(const RecordJacobian&)> visit = nullptr) {
  InformationOptions io = StaticInformationOptions(c, keep_blocks);
  io.visit = std::move(visit);
  return ComputeInformation(pb, io);
}

// One LM solve under the layer's convergence policy. With per-image poses: SPARSE_SCHUR. Each pose is two blocks
// (q, p) in one residual, so Ceres's Schur elimination can take only one of them per image and the reduced system
// keeps the other: 3 columns per image beside the intrinsics, an arrow matrix that DENSE_SCHUR factors as a dense
// (3 n + 9)^2 matrix (EuRoC's 1,416 images: 90 % of camera_only's 2.5 min) and SPARSE_SCHUR in O(n) (16 s; the
// same optimum to 1e-13).
ceres::Solver::Summary RunSolver(Problem* pb, const StaticConfig& c) {
  return SolveWithSolverKeys(c, HasLocalPoses(c) ? ceres::SPARSE_SCHUR : ceres::DENSE_QR, &pb->ceres());
}

// Variance components (Helmert / Foerstner) of the hand_eye problem with estimated robot poses — a plug-in of the
// static problems: the layer's variance factor is one number for all residuals, but here three groups (corner
// pixels, robot rotation, robot position) have unknown noise and must be weighed against each other. Per group k
// the whitened sum of squares ss_k and the redundancy
//   red_k = sum over the group's rows of (1 - [J H^-1 J^T]_rr),   sum_k red_k = rows - parameters,
// with H^-1 by blocks from the Schur complement (S^-1 = s_inv):
//   C_gg = S^-1, C_gl = -S^-1 H_gl H_ll^-1, C_ll = H_ll^-1 + H_ll^-1 H_gl^T S^-1 H_gl H_ll^-1.
// The update sigma_k <- sigma_k sqrt(ss_k / red_k) is iterated to its fixed point by the caller.
struct GroupStats {
  double ss[3] = {0, 0, 0};
  double red[3] = {0, 0, 0};
};

GroupStats VarianceComponents(const Problem& pb, const StaticConfig& c) {
  std::vector<RecordJacobian> rec;
  const Information info =
      StaticInformation(pb, c, true, [&rec](const RecordJacobian& r) { rec.push_back(r); });
  const Eigen::MatrixXd s_inv = info.S.ldlt().solve(Eigen::MatrixXd::Identity(info.S.rows(), info.S.cols()));
  GroupStats g;
  const int ng = static_cast<int>(s_inv.rows());
  for (size_t i = 0; i < rec.size(); ++i) {
    const Eigen::Matrix<double, 6, 6> h_ll = info.h_nn_blocks[i];
    const Eigen::MatrixXd h_gl = info.h_cn.middleCols(6 * i, 6);
    const Eigen::Matrix<double, 6, 6> hi = h_ll.inverse();
    const Eigen::MatrixXd cgl = -s_inv * h_gl * hi;
    const Eigen::Matrix<double, 6, 6> cll = hi + hi * h_gl.transpose() * s_inv * h_gl * hi;
    const int m = static_cast<int>(rec[i].res.size());
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, ng + 6);
    A.leftCols(ng) = rec[i].DenseJc(ng);
    for (const auto& [col, J] : rec[i].jn) A.middleCols(ng + col - 6 * static_cast<int>(i), J.cols()) = J;
    Eigen::MatrixXd C(ng + 6, ng + 6);
    C << s_inv, cgl, cgl.transpose(), cll;
    const Eigen::VectorXd p = ((A * C).cwiseProduct(A)).rowwise().sum();
    for (int r = 0; r < m; ++r) {
      const int k = r < m - 6 ? 0 : r < m - 3 ? 1 : 2;
      g.ss[k] += rec[i].res[r] * rec[i].res[r];
      g.red[k] += 1.0 - p[r];
    }
  }
  return g;
}

// T_cam_target of image i at the current state.
Pose CameraTarget(const StaticConfig& c, const StaticState& s, const StaticInput& in, size_t i) {
  if (c.kind == StaticKind::kCameraOnly) return GetPose(s.q[i].data(), s.p[i].data());
  const Pose T_bt = c.robot_poses_estimated ? GetPose(s.q[i].data(), s.p[i].data()) : in.stations[i];
  return CameraFromTarget(c.rig.Station(T_bt), GetPose(s.q_tc, s.p_tc), GetPose(s.q_bg, s.p_bg));
}

// The corner residuals u_pred - u_meas (px) of every image at the current state; a corner that does not project
// (behind the camera) gets an infinite residual.
std::vector<std::vector<Eigen::Vector2d>> CornerResiduals(const StaticConfig& c, const StaticState& s,
                                                          const StaticInput& in) {
  std::vector<std::vector<Eigen::Vector2d>> e(in.ims.size());
  for (size_t i = 0; i < in.ims.size(); ++i) {
    const ImageData& im = in.ims[i];
    const Pose T = CameraTarget(c, s, in, i);
    for (size_t j = 0; j < im.points.size(); ++j) {
      double uv[2];
      const double inf = std::numeric_limits<double>::infinity();
      const Eigen::Vector3d X = s.warped ? s.extent.Bend(im.points[j], s.warp) : im.points[j];
      e[i].push_back(Project(s.lens, s.intr, Eigen::Vector3d(T * X), uv)
                         ? Eigen::Vector2d(uv[0] - im.uv[j].x(), uv[1] - im.uv[j].y())
                         : Eigen::Vector2d(inf, inf));
    }
  }
  return e;
}

// Pixel residuals at the current state: sum of squared pixel errors, per image RMS (px per component), and the
// per-sensor statistics of result.yaml (layer keys) with the stated noise sigma_px; with the robot poses estimated
// also the stations' robot residuals (estimated against measured pose) at sigma_rot, sigma_pos.
struct PixelStats {
  double ss = 0;
  long corners = 0;
  std::vector<double> image_rms;
  ResidualStats stats;
  double robot_rotation_ss = 0;
};

PixelStats Pixels(const StaticConfig& c, const StaticState& s, const StaticInput& in, double sigma_px,
                  double sigma_rot, double sigma_pos) {
  PixelStats st;
  const auto e = CornerResiduals(c, s, in);
  for (size_t i = 0; i < in.ims.size(); ++i) {
    const ImageData& im = in.ims[i];
    double iss = 0;
    for (const Eigen::Vector2d& r : e[i]) {
      if (!std::isfinite(r.x())) continue;  // does not project
      const double e2 = r.squaredNorm();
      iss += e2;
      st.stats.Add(sensor_key::kCamera, "px", e2, 2, sigma_px, &c.loss);
    }
    st.ss += iss;
    st.corners += static_cast<long>(im.points.size());
    st.image_rms.push_back(im.points.empty() ? 0.0 : std::sqrt(iss / (2.0 * im.points.size())));
    if (c.robot_poses_estimated)
      st.robot_rotation_ss += AddStationRobotResiduals(in.stations[i], GetPose(s.q[i].data(), s.p[i].data()),
                                                       sigma_rot, sigma_pos, &st.stats);
  }
  return st;
}

// The solve and its noise figures.
struct StaticSolve {
  std::unique_ptr<Problem> pb;  // the last problem, built with weight 1 / sigma_built
  ceres::Solver::Summary sum;
  int iterations = 0, passes = 0;
  double sigma_cfg = 0, sigma_built = 0, sigma_hat = 0, sigma_used = 0;
  double sigma_rot_cfg = 0, sigma_pos_cfg = 0, sigma_rot = 0, sigma_pos = 0;
  long n_params = 0, dof = 0;
  GroupStats vce;
  int vce_iterations = 0;
};

// Fixed noise or the a-posteriori pixel noise sigma_px = sqrt(sum |e|^2 / (2 N - n)); with a robust loss and the
// noise estimated, a second pass at the estimated sigma (the loss's scale is in sigmas).
void SolveWithPixelNoise(const StaticConfig& c, const StaticInput& in, const char* method, StaticState* s,
                         StaticSolve* o) {
  double sigma = o->sigma_cfg;
  o->passes = (c.estimate_noise && c.loss.type != LossType::kNone) ? 2 : 1;
  for (int pass = 0; pass < o->passes; ++pass) {
    o->sigma_built = sigma;
    o->pb = BuildProblem(c, in, sigma, s);
    o->sum = RunSolver(o->pb.get(), c);
    o->iterations += static_cast<int>(o->sum.iterations.size()) - 1;
    if (!c.quiet)
      std::fprintf(stderr, "solve: %s pass %d: %d iterations, cost %.6e -> %.6e (%s)\n", method, pass + 1,
                   static_cast<int>(o->sum.iterations.size()) - 1, o->sum.initial_cost, o->sum.final_cost,
                   ceres::TerminationTypeToString(o->sum.termination_type));
    const PixelStats px = Pixels(c, *s, in, sigma, 1.0, 1.0);
    o->n_params = o->pb->num_calibration() + o->pb->num_nuisance();
    o->dof = 2 * px.corners - o->n_params;
    if (o->dof <= 0) throw SolveError(std::string(method) + ": not more residuals than parameters");
    o->sigma_hat = std::sqrt(px.ss / o->dof);
    if (c.estimate_noise) sigma = o->sigma_hat;
  }
  o->sigma_used = c.estimate_noise ? o->sigma_hat : o->sigma_cfg;
}

// Robot poses estimated: solve + variance components iterated to their fixed point (every group whose noise is
// estimated: pixels with noise.estimate_from_residuals, the robot's two with robot_noise.estimate_from_residuals).
void SolveWithVarianceComponents(const StaticConfig& c, const StaticInput& in, StaticState* s, StaticSolve* o) {
  double sigma = o->sigma_cfg;
  for (int it = 0; it < c.max_variance_iterations; ++it) {
    o->sigma_built = sigma;
    o->pb = BuildProblem(c, in, sigma, s, o->sigma_rot, o->sigma_pos);
    o->sum = RunSolver(o->pb.get(), c);
    o->iterations += static_cast<int>(o->sum.iterations.size()) - 1;
    ++o->vce_iterations;
    o->vce = VarianceComponents(*o->pb, c);
    double f[3];
    for (int k = 0; k < 3; ++k) f[k] = o->vce.red[k] > 0.5 ? std::sqrt(o->vce.ss[k] / o->vce.red[k]) : 1.0;
    if (!c.estimate_noise) f[0] = 1.0;
    if (!c.estimate_robot_noise) f[1] = f[2] = 1.0;
    if (!c.quiet)
      std::fprintf(stderr,
                   "solve: hand_eye (robot poses estimated) iteration %d: %d LM iterations; sigma_px %.4f px, robot "
                   "%.4f deg %.3f mm; redundancy %.1f %.1f %.1f\n",
                   it + 1, static_cast<int>(o->sum.iterations.size()) - 1, sigma, o->sigma_rot * 180 / M_PI,
                   o->sigma_pos * 1e3, o->vce.red[0], o->vce.red[1], o->vce.red[2]);
    if (std::abs(f[0] - 1) < 1e-6 && std::abs(f[1] - 1) < 1e-6 && std::abs(f[2] - 1) < 1e-6) break;
    if (it + 1 == c.max_variance_iterations)
      throw SolveError("hand_eye: the variance components did not converge within " +
                       std::to_string(c.max_variance_iterations) + " iterations");
    sigma *= f[0];
    o->sigma_rot *= f[1];
    o->sigma_pos *= f[2];
  }
  o->passes = 1;
  o->n_params = o->pb->num_calibration() + o->pb->num_nuisance();
  o->sigma_hat = o->sigma_used = o->sigma_built;
  long corners = 0;
  for (const auto& im : in.ims) corners += static_cast<long>(im.points.size());
  o->dof = 2 * corners + 6L * static_cast<long>(in.ims.size()) - o->n_params;
}

StaticSolve Solve(const Dataset& d, const StaticConfig& c, const std::string& cfg, const StaticInput& in,
                  const char* method, StaticState* s) {
  StaticSolve o;
  o.sigma_cfg = c.corner_px ? *c.corner_px : d.noise.corner_px;
  o.sigma_rot = o.sigma_rot_cfg = c.robot_rotation_rad ? *c.robot_rotation_rad : d.noise.robot_rotation_rad;
  o.sigma_pos = o.sigma_pos_cfg = c.robot_position_m ? *c.robot_position_m : d.noise.robot_position_m;
  if (!c.robot_poses_estimated) {
    SolveWithPixelNoise(c, in, method, s, &o);
    return o;
  }
  if (!(o.sigma_rot > 0 && o.sigma_pos > 0))
    throw InputError(cfg, "key robot_noise", "robot_poses: estimated needs robot noise > 0 (rotation_rad, position_m)");
  SolveWithVarianceComponents(c, in, s, &o);
  return o;
}

// ---- outlier rounds (problem/outliers.h) and the lens model chosen by the data ----

// Every corner of the images in use and which of them are outliers; the problem is solved on the others.
struct CornerSets {
  StaticInput full;                         // all corners of the images still used (their poses are s.q / s.p)
  std::vector<std::vector<bool>> outlier;   // parallel to full.ims[i].points
  std::map<std::pair<int64_t, int>, int> first_round;  // (stamp, id) -> the round it was first rejected
};

CornerSets AllCorners(const StaticInput& in) {
  CornerSets cs;
  cs.full = in;
  for (const auto& im : in.ims) cs.outlier.emplace_back(im.points.size(), false);
  return cs;
}

StaticInput Inliers(const CornerSets& cs) {
  StaticInput in = cs.full;
  for (size_t i = 0; i < in.ims.size(); ++i) {
    ImageData& im = in.ims[i];
    size_t w = 0;
    for (size_t j = 0; j < im.points.size(); ++j) {
      if (cs.outlier[i][j]) continue;
      im.points[w] = im.points[j];
      im.uv[w] = im.uv[j];
      im.ids[w] = im.ids[j];
      ++w;
    }
    im.points.resize(w);
    im.uv.resize(w);
    im.ids.resize(w);
  }
  return in;
}

// Classifies every corner of cs->full at the state s: an outlier when |e| > k sigma_i (sigma_robust of all of
// them, or with scale: image the image's own within [1, 4] times that; problem/outliers.h), so a corner rejected
// while the fit was pulled by the others comes back once it fits. An image left with fewer than 4 inliers is
// dropped with its pose (and station) for good. Returns how many corners changed class; log->rejected becomes the
// current outliers.
long Reclassify(const Dataset& d, const StaticConfig& c, int round, CornerSets* cs, StaticState* s, OutlierLog* log) {
  const auto e = CornerResiduals(c, *s, cs->full);
  std::vector<std::vector<double>> image_norms(e.size());  // |e| per image, and of all images
  std::vector<double> norms;
  for (size_t i = 0; i < e.size(); ++i)
    for (const auto& r : e[i]) {
      image_norms[i].push_back(r.norm());
      norms.push_back(image_norms[i].back());
    }
  const double sr = RobustSigma2d(norms);
  log->sigma_robust.push_back(sr);
  long changed = 0;
  long own_scale = 0;
  std::vector<bool> keep_image(cs->full.ims.size(), true);
  log->rejected.clear();
  for (size_t i = 0; i < cs->full.ims.size(); ++i) {
    const ImageData& im = cs->full.ims[i];
    const int64_t stamp = d.images[im.index].stamp_ns;
    size_t inliers = 0;
    const double si = ImageOutlierScale(c.outliers, sr, image_norms[i]);
    own_scale += si > sr;
    const double lim = c.outliers.threshold_sigmas * si;
    for (size_t j = 0; j < im.points.size(); ++j) {
      const bool out = !(image_norms[i][j] <= lim);
      changed += out != cs->outlier[i][j];
      cs->outlier[i][j] = out;
      if (!out) {
        ++inliers;
        continue;
      }
      const auto key = std::make_pair(stamp, im.ids[j]);
      cs->first_round.emplace(key, round);
      log->rejected.push_back({stamp, im.ids[j], e[i][j].x(), e[i][j].y(), cs->first_round[key]});
    }
    if (inliers < 4) keep_image[i] = false;
  }
  log->images_own_scale.push_back(own_scale);
  // Images dropped: their outliers stay listed (with the residual they had), the image is recorded.
  size_t w = 0;
  for (size_t i = 0; i < cs->full.ims.size(); ++i) {
    if (!keep_image[i]) {
      const int64_t stamp = d.images[cs->full.ims[i].index].stamp_ns;
      log->images_dropped.push_back(stamp);
      for (const auto& r : log->rejected)
        if (r.stamp_ns == stamp) log->dropped_rejected.push_back(r);
      log->rejected.erase(std::remove_if(log->rejected.begin(), log->rejected.end(),
                                         [stamp](const RejectedCorner& r) { return r.stamp_ns == stamp; }),
                          log->rejected.end());
      continue;
    }
    if (w != i) {  // (a self-move would empty the vectors)
      cs->full.ims[w] = std::move(cs->full.ims[i]);
      cs->outlier[w] = std::move(cs->outlier[i]);
      if (!cs->full.stations.empty()) cs->full.stations[w] = cs->full.stations[i];
      if (!s->q.empty()) {
        s->q[w] = s->q[i];
        s->p[w] = s->p[i];
      }
    }
    ++w;
  }
  cs->full.ims.resize(w);
  cs->outlier.resize(w);
  if (!cs->full.stations.empty()) cs->full.stations.resize(w);
  if (!s->q.empty()) {
    s->q.resize(w);
    s->p.resize(w);
  }
  if (cs->full.ims.size() < 3)
    throw SolveError("outlier rejection left fewer than 3 images with >= 4 corners (sigma_robust " +
                     std::to_string(sr) + " px); set outliers: {reject: false} to solve with every corner");
  return changed;
}

// Solve on the inliers, then (outliers.reject) classify every corner again and solve again until no corner
// changes class, at most max_rounds times. `log` carries over between calls (the lens selection continues it).
StaticSolve SolveRejecting(const Dataset& d, const StaticConfig& c, const std::string& cfg, const char* method,
                           CornerSets* cs, StaticInput* in, StaticState* s, OutlierLog* log) {
  *in = Inliers(*cs);
  StaticSolve o = Solve(d, c, cfg, *in, method, s);
  ++log->rounds;
  if (!c.outliers.enabled) return o;
  for (int k = 0; k < c.outliers.max_rounds; ++k) {
    const long changed = Reclassify(d, c, log->rounds, cs, s, log);
    if (!c.quiet)
      std::fprintf(stderr,
                   "solve: %s outliers round %d: sigma_robust %.4f px (%ld image(s) judged against their own larger "
                   "spread), %zu corner(s) beyond %.1f sigma, %ld changed class%s\n",
                   method, log->rounds, log->sigma_robust.back(), log->images_own_scale.back(), log->rejected.size(),
                   c.outliers.threshold_sigmas, changed, changed > 0 ? "; solving again" : "");
    if (changed == 0) break;
    *in = Inliers(*cs);
    o = Solve(d, c, cfg, *in, method, s);
    ++log->rounds;
  }
  return o;
}

// The distortion entry the selection decides: k3 (pinhole-radtan) or k4 (equidistant), held at 0 or free.
const char* SelectedEntry(LensModel lens) { return lens == LensModel::kEquidistant ? "k4" : "k3"; }

int IntrinsicIndex(LensModel lens, const std::string& name) {
  for (int k = 0; k < 9; ++k)
    if (name == IntrinsicName(lens, k)) return k;
  throw SolveError("unknown intrinsic " + name);
}

StaticConfig WithEntry(StaticConfig c, const std::string& entry, bool held) {
  auto& f = c.fixed_intrinsics;
  f.erase(std::remove(f.begin(), f.end(), entry), f.end());
  if (held) f.push_back(entry);
  return c;
}

// Two candidate models solved on the same corners `in` (k[0] the smaller, k[1] the larger; their configuration,
// state and solve): each one's parameters, rows (2 per corner) and sum of squared pixel errors, then ScoreByBic.
void ScorePixelsByBic(const StaticInput& in, const StaticConfig* const cfgs[2], const StaticState* const st[2],
                      const StaticSolve* const os[2], ModelScore k[2]) {
  for (int i = 0; i < 2; ++i) {
    const PixelStats px = Pixels(*cfgs[i], *st[i], in, 1.0, 1.0, 1.0);
    k[i].parameters = os[i]->n_params;
    k[i].rows = 2 * px.corners;
    k[i].ss = px.ss;
  }
  ScoreByBic(k);
}

// The lens selection's result.yaml node.
YAML::Node LensSelectionNode(const std::string& entry, const ModelScore& held, const ModelScore& free,
                             bool chose_free) {
  YAML::Node n;
  n["entry"] = entry;
  n["chosen"] = chose_free ? entry + " free" : entry + " held at 0";
  n["criterion"] = "BIC = sum |u_pred - u_meas|^2 / sigma^2 + parameters * ln(rows) on the same corners (the "
                   "inliers of the larger model), sigma^2 = ss / (rows - parameters) of the larger model; the "
                   "lower wins";
  n["held"] = CandidateNode(held, "rms_px");
  n["free"] = CandidateNode(free, "rms_px");
  n["bic_held_minus_free"] = held.bic - free.bic;
  return n;
}

}  // namespace

double AddStationRobotResiduals(const Pose& measured, const Pose& estimated, double sigma_rot, double sigma_pos,
                                ResidualStats* stats) {
  const double er2 = LogQ(Eigen::Quaterniond(measured.q.conjugate() * estimated.q)).squaredNorm();
  stats->Add(sensor_key::kRobotRotation, "rad", er2, 3, sigma_rot);
  stats->Add(sensor_key::kRobotPosition, "m", (estimated.p - measured.p).squaredNorm(), 3, sigma_pos);
  return er2;
}

void ScoreByBic(ModelScore k[2]) {
  const double sigma2 = k[1].ss / static_cast<double>(k[1].rows - k[1].parameters);
  for (int i = 0; i < 2; ++i)
    k[i].bic = k[i].ss / sigma2 + static_cast<double>(k[i].parameters) * std::log(double(k[i].rows));
}

YAML::Node WarpSelectionNode(const ModelScore& flat, const ModelScore& warped, const double warp[2],
                             const std::string& criterion, const char* rms_key) {
  YAML::Node n;
  n["chosen"] = warped.bic < flat.bic ? "warped (target.warp_x, target.warp_y estimated)" : "flat";
  n["criterion"] = criterion;
  n["flat"] = CandidateNode(flat, rms_key);
  n["warped"] = CandidateNode(warped, rms_key);
  n["warped"]["warp_m"].push_back(warp[0]);
  n["warped"]["warp_m"].push_back(warp[1]);
  n["warped"]["warp_m"].SetStyle(YAML::EmitterStyle::Flow);
  n["bic_flat_minus_warped"] = flat.bic - warped.bic;
  return n;
}

namespace {

// fixed_intrinsics: auto — the model with the selected entry free (after its outlier rounds) against the same
// with the entry held at 0 on the same corners; the held model, when it wins, gets its own outlier rounds.
StaticSolve SolveSelectingLens(const Dataset& d, StaticConfig* c, const std::string& cfg, const char* method,
                               CornerSets* cs, StaticInput* in, StaticState* s, OutlierLog* log,
                               YAML::Node* selection) {
  const std::string entry = SelectedEntry(s->lens);
  const StaticConfig c_free = WithEntry(*c, entry, false), c_held = WithEntry(*c, entry, true);
  StaticSolve o_free = SolveRejecting(d, c_free, cfg, method, cs, in, s, log);
  StaticState s_held = *s;
  s_held.intr[IntrinsicIndex(s->lens, entry)] = 0.0;
  StaticSolve o_held = Solve(d, c_held, cfg, *in, method, &s_held);
  ModelScore k[2];  // [held, free]
  const StaticState* st[2] = {&s_held, s};
  const StaticSolve* os[2] = {&o_held, &o_free};
  const StaticConfig* cfgs[2] = {&c_held, &c_free};
  ScorePixelsByBic(*in, cfgs, st, os, k);
  const bool chose_free = k[1].bic < k[0].bic;
  if (!c->quiet)
    std::fprintf(stderr, "solve: lens model: %s (BIC held %.1f, free %.1f; RMS %.4f / %.4f px)\n",
                 chose_free ? (entry + " free").c_str() : (entry + " held at 0").c_str(), k[0].bic, k[1].bic,
                 std::sqrt(k[0].ss / k[0].rows), std::sqrt(k[1].ss / k[1].rows));
  *selection = LensSelectionNode(entry, k[0], k[1], chose_free);
  if (chose_free) {
    *c = c_free;
    return o_free;
  }
  *c = c_held;
  *s = s_held;
  // Solved again on `s` (the comparison's problem points into s_held), from its optimum, with the held model's own
  // outlier rounds.
  return SolveRejecting(d, *c, cfg, method, cs, in, s, log);
}

// target_warp: auto — the solve with the board warp estimated (`o`, on state `s`, after its lens selection and
// outlier rounds) against the same corners with the target flat, by BIC as the lens selection (sigma^2 that of
// the warped model); the flat model, when it wins, gets its own outlier rounds. The choice and both criteria in
// `selection` (result.yaml warp_selection:).
StaticSolve SelectWarp(const Dataset& d, const StaticConfig& c, const std::string& cfg, const char* method,
                       CornerSets* cs, StaticInput* in, StaticState* s, OutlierLog* log, StaticSolve o,
                       YAML::Node* selection) {
  StaticState s_flat = *s;
  s_flat.warped = false;
  s_flat.warp[0] = s_flat.warp[1] = 0.0;
  StaticSolve o_flat = Solve(d, c, cfg, *in, method, &s_flat);
  ModelScore k[2];  // [flat, warped]
  const StaticState* st[2] = {&s_flat, s};
  const StaticSolve* os[2] = {&o_flat, &o};
  const StaticConfig* cfgs[2] = {&c, &c};
  ScorePixelsByBic(*in, cfgs, st, os, k);
  const bool warped = k[1].bic < k[0].bic;
  if (!c.quiet)
    std::fprintf(stderr, "solve: target: %s (BIC flat %.1f, warped %.1f; warp %.3f %.3f mm; RMS %.4f / %.4f px)\n",
                 warped ? "warped" : "flat", k[0].bic, k[1].bic, s->warp[0] * 1e3, s->warp[1] * 1e3,
                 std::sqrt(k[0].ss / k[0].rows), std::sqrt(k[1].ss / k[1].rows));
  *selection = WarpSelectionNode(
      k[0], k[1], s->warp,
      "BIC = sum |u_pred - u_meas|^2 / sigma^2 + parameters * ln(rows) on the same corners (the inliers of the "
      "warped model), sigma^2 = ss / (rows - parameters) of the warped model; the lower wins",
      "rms_px");
  if (warped) return o;
  // Solved again on `s` (o_flat's problem points into s_flat), from the flat optimum, with its own outlier rounds.
  *s = s_flat;
  return SolveRejecting(d, c, cfg, method, cs, in, s, log);
}

// residuals_camera.csv of the final state: every corner of every image used (stamp_ns, corner_id, u, v, du, dv in
// px, du = u_pred - u_meas, as the joint writes it) with a last column `outlier` (1: rejected by the outlier rounds;
// a rejected corner of an image dropped by them keeps the residual it had when it was rejected).
std::string ResidualsCsv(const Dataset& d, const StaticConfig& c, const StaticState& s, const CornerSets& cs,
                         const OutlierLog& log) {
  std::string out = "stamp_ns,corner_id,u,v,du,dv,outlier\n";
  char buf[160];
  const auto row = [&](int64_t t, int id, const Eigen::Vector2d& uv, double du, double dv, bool outlier) {
    std::snprintf(buf, sizeof buf, "%lld,%d,%.4f,%.4f,%.5f,%.5f,%d\n", static_cast<long long>(t), id, uv.x(), uv.y(),
                  du, dv, outlier ? 1 : 0);
    out += buf;
  };
  const auto e = CornerResiduals(c, s, cs.full);
  for (size_t i = 0; i < cs.full.ims.size(); ++i) {
    const ImageData& im = cs.full.ims[i];
    const int64_t stamp = d.images[im.index].stamp_ns;
    for (size_t j = 0; j < im.points.size(); ++j)
      if (std::isfinite(e[i][j].x())) row(stamp, im.ids[j], im.uv[j], e[i][j].x(), e[i][j].y(), cs.outlier[i][j]);
  }
  for (const auto& r : log.dropped_rejected)
    for (const ImageObs& im : d.images)
      if (im.stamp_ns == r.stamp_ns)
        for (size_t j = 0; j < im.ids.size(); ++j)
          if (im.ids[j] == r.id) row(r.stamp_ns, r.id, im.uv[j], r.du, r.dv, true);
  return out;
}

// result.yaml noise: the pixel noise used for the sigmas, where it comes from, and the robot's variance components.
YAML::Node NoiseNode(const StaticConfig& c, const StaticSolve& o, long corners) {
  YAML::Node noise;
  noise["corner_px"] = o.sigma_used;
  noise["source"] = c.robot_poses_estimated && c.estimate_noise
                        ? "variance component with the robot's (sigma^2 = ss / redundancy, iterated)"
                    : c.estimate_noise ? "estimated from the residuals: sqrt(sum |e|^2 / (2 N - n))"
                                     : (c.corner_px ? "configured (noise.corner_px of the configuration)"
                                                    : "configured (noise.corner_px of the dataset)");
  noise["corner_px_estimated"] = o.sigma_hat;
  noise["corner_px_configured"] = o.sigma_cfg;
  noise["corners"] = corners;
  noise["parameters"] = o.n_params;
  noise["degrees_of_freedom"] = o.dof;
  noise["note"] = "sigma of every estimate = sqrt(diag((J^T J)^-1)) * corner_px, per-image poses marginalised; "
                  "the toolbox's *_error values are about 3 of these";
  if (c.robot_poses_estimated) {
    YAML::Node rn;
    rn["rotation_rad"] = o.sigma_rot;
    rn["position_m"] = o.sigma_pos;
    rn["rotation_rad_configured"] = o.sigma_rot_cfg;
    rn["position_m_configured"] = o.sigma_pos_cfg;
    rn["source"] = c.estimate_robot_noise ? "variance components (Helmert): sigma_k^2 = ss_k / redundancy_k, iterated"
                                          : "configured";
    rn["redundancy"] = YAML::Node(YAML::NodeType::Sequence);
    for (double v : o.vce.red) rn["redundancy"].push_back(v);
    rn["redundancy"].SetStyle(YAML::EmitterStyle::Flow);
    rn["redundancy_groups"] = "[corner pixels, robot rotation, robot position]";
    rn["iterations"] = o.vce_iterations;
    noise["robot"] = rn;
    noise["note"] = "sigma of every estimate = sqrt(diag(H^-1)) of the residuals whitened by the noise figures above "
                    "(station poses marginalised)";
  }
  return noise;
}

// camera_only's projection uncertainty (projection_uncertainty.h): mrcal's mean-frames propagation through the
// intrinsics and every board pose (a plug-in: the layer's covariance holds the board poses marginalised, mrcal's
// figure needs their blocks H_ii, H_gi), and beside it the intrinsics-only figure of the same grid.
YAML::Node ProjectionUncertaintyNode(const Dataset& d, const StaticConfig& c, const StaticState& s, const Problem& pb,
                                     const Information& info, const Marginal& m, double scale2) {
  const double t_pu0 = WallSeconds();
  const ParamBlock* intr = pb.table().Find(s.intr);
  const std::vector<int> free = intr->FreeEntries();
  const int nf = static_cast<int>(free.size());
  // The calibration columns: the free intrinsics, then the board warp's two (camera_only has no other block).
  const int ng = nf + (s.warped ? 2 : 0);
  if (info.S.rows() != ng) throw SolveError("projection uncertainty: unexpected calibration columns");
  std::vector<Eigen::Matrix<double, 6, 6>> h_ll;
  std::vector<Eigen::MatrixXd> h_gl;
  std::vector<Eigen::Vector3d> p_ct;
  for (size_t i = 0; i < s.q.size(); ++i) {
    h_ll.push_back(info.h_nn_blocks[i]);
    h_gl.push_back(info.h_cn.block(0, 6 * i, ng, 6));
    p_ct.emplace_back(s.p[i][0], s.p[i][1], s.p[i][2]);
  }
  const Eigen::MatrixXd cov = scale2 * m.cov;
  const ProjectionUncertaintyGrid g = ComputeProjectionUncertainty(
      s.lens, s.intr, d.camera.width, d.camera.height, *c.projection_uncertainty,
      MeanFramesCovariance(s.lens, s.intr, free, cov.topLeftCorner(ng, ng), h_ll, h_gl, p_ct, scale2),
      "intrinsics and every board pose, sigma_px = noise.corner_px; the point mapped through the mean of the "
      "board-pose perturbations (mrcal 2.2's method)");
  const ProjectionUncertaintyGrid gi =
      ComputeProjectionUncertainty(s.lens, s.intr, d.camera.width, d.camera.height, *c.projection_uncertainty,
                                   IntrinsicsOnlyCovariance(s.lens, s.intr, m.tangent_names, cov), "intrinsics only");
  YAML::Node pu = ProjectionUncertaintySummary(g, "");
  YAML::Node io;
  io["centre"] = gi.centre;
  io["mean"] = gi.mean;
  io["worst"] = gi.max;
  io["note"] = "the point held fixed in the camera frame, intrinsics covariance alone (what a joint result gives)";
  pu["intrinsics_only"] = io;
  pu["time_s"] = WallSeconds() - t_pu0;
  pu["grid_rows"] = ProjectionUncertaintyGridNode(g);
  return pu;
}

YAML::Node SolverNode(const StaticConfig& c, const char* method, const StaticState& s, const StaticInput& in,
                      const InitInfo& init, const StaticSolve& o, const Marginal& m) {
  YAML::Node solver;
  solver["problem"] = method;
  solver["lens_model"] = LensModelName(s.lens);
  solver["images_used"] = static_cast<int>(in.ims.size());
  solver["images_skipped_fewer_than_4_corners"] = in.skipped_few;
  solver["iterations"] = o.iterations;
  solver["passes"] = o.passes;
  solver["termination"] = ceres::TerminationTypeToString(o.sum.termination_type);
  solver["message"] = o.sum.message;
  solver["final_cost"] = o.sum.final_cost;
  solver["loss"] = LossName(c.loss.type);
  solver["loss_scale_sigmas"] = c.loss.scale;
  solver["robot_poses"] = c.kind != StaticKind::kHandEye ? "not used"
                          : c.robot_poses_estimated ? "estimated per station (measurements with noise robot_noise)"
                                                    : "taken as exact (stations)";
  solver["init_intrinsics"] = c.nominal_intrinsics ? "nominal (configuration)" : "Zhang (cv::calibrateCamera)";
  if (!c.intrinsics_source.empty()) solver["intrinsics_source"] = c.intrinsics_source;
  solver["zhang_images"] = init.zhang_images;
  solver["zhang_rms_px"] = init.zhang_rms;
  solver["hand_eye_init_stations"] = init.hand_eye_frames;
  solver["covariance_method"] = HasLocalPoses(c) ? "Schur complement over the 6x6 per-image pose blocks (problem layer)"
                                                  : "inverse of the information (problem layer)";
  const YAML::Node ev = m.observability["eigenvalues_scaled"];
  if (ev && ev.size() > 0) {
    const double emin = ev[0].as<double>(), emax = ev[ev.size() - 1].as<double>();
    solver["information_condition_scaled"] = emin > 0 ? emax / emin : std::numeric_limits<double>::infinity();
  }
  return solver;
}

// The result: estimates with the layer's statuses and sigmas (the covariance from the last problem's weights
// 1 / sigma_built, rescaled to the noise stated), residual statistics, noise, images, projection uncertainty.
Result MakeResult(const Dataset& d, const StaticConfig& c, const char* method, const StaticState& s,
                  const StaticInput& in, const InitInfo& init, const StaticSolve& o, const OutlierLog& log,
                  const YAML::Node& lens_selection, double t0, double t_init) {
  const double t_cov0 = WallSeconds();
  const bool with_pu = c.kind == StaticKind::kCameraOnly && c.projection_uncertainty && o.pb->num_calibration() > 0;
  const Information info = StaticInformation(*o.pb, c, with_pu);
  Marginal m = Marginalise(info.S, o.pb->table().CalibrationNames(), kUnobservableRatio);
  if (!c.quiet) WarnObservability(m);
  const double scale2 = (o.sigma_used / o.sigma_built) * (o.sigma_used / o.sigma_built);
  const YAML::Node correlation = WidenForTimeCorrelation(
      *o.pb, StaticInformationOptions(c, false),
      [&](const ResidualRecord& rec) {
        return rec.family == Family::kCorners ? d.images[in.ims[rec.index].index].stamp_ns : kNoStamp;
      },
      m.tangent_names, scale2, c.time_correlation, c.quiet, &m.cov);
  const double t_cov = WallSeconds() - t_cov0;
  Result r;
  r.method = method;
  r.dataset = d.problem_file;
  const int n_intr = s.lens == LensModel::kEquidistant ? 8 : 9;
  for (int k = 0; k < n_intr; ++k)
    AppendEstimate(&r.estimates, std::string("camera.") + IntrinsicName(s.lens, k), s.intr[k], k < 4 ? "px" : "1");
  if (c.kind == StaticKind::kHandEye) {
    AppendPoseEstimates(&r.estimates, c.rig.x_name, GetPose(s.q_tc, s.p_tc));
    AppendPoseEstimates(&r.estimates, c.rig.z_name, GetPose(s.q_bg, s.p_bg));
    r.extra["rig"] = c.rig.name();
  }
  if (s.warped) {
    AppendEstimate(&r.estimates, "target.warp_x", s.warp[0], "m");
    AppendEstimate(&r.estimates, "target.warp_y", s.warp[1], "m");
  }
  FillEstimates(m, nullptr, nullptr, &r, scale2);
  r.extra["observability"] = m.observability;
  if (correlation) r.extra["time_correlation"] = correlation;
  const PixelStats px = Pixels(c, s, in, o.sigma_used, o.sigma_rot, o.sigma_pos);
  r.residuals = px.stats.Finish();
  r.variance_factor = VarianceFactor(info.chi2, info.num_residuals, o.n_params);
  r.extra["noise"] = NoiseNode(c, o, px.corners);
  YAML::Node images;
  for (size_t i = 0; i < in.ims.size(); ++i) {
    YAML::Node n;
    n["stamp_ns"] = d.images[in.ims[i].index].stamp_ns;
    n["corners"] = static_cast<int>(in.ims[i].points.size());
    n["rms_px"] = px.image_rms[i];
    if (c.kind == StaticKind::kCameraOnly) n["T_cam_target"] = PoseNode(GetPose(s.q[i].data(), s.p[i].data()));
    images.push_back(n);
  }
  r.extra["images"] = images;
  r.extra["outliers"] = OutlierNode(log);
  if (lens_selection) r.extra["lens_selection"] = lens_selection;
  if (with_pu) r.extra["projection_uncertainty"] = ProjectionUncertaintyNode(d, c, s, *o.pb, info, m, scale2);
  YAML::Node solver = SolverNode(c, method, s, in, init, o, m);
  YAML::Node times;
  times["initialisation_s"] = t_init;
  times["covariance_s"] = t_cov;
  times["total_s"] = WallSeconds() - t0;
  solver["times"] = times;
  r.solver = solver;
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------

bool TargetWarpExtent(const Dataset& d, const StaticConfig& c, BoardWarp* w, std::string* why) {
  *w = BoardWarp{};
  std::string reason;
  const int off = FirstPointOffPlane(d.target.points, 1e-12);
  if (off >= 0)
    reason = "a board warp needs a planar target (z = 0 in its frame); " + d.problem_file +
             "'s target has a point at z = " + std::to_string(d.target.points[off].z()) + " m";
  if (reason.empty() && !BoardWarp::Of(d.target.points, w))
    reason = "a board warp needs a target that spans its x and y axes (" + d.problem_file + ")";
  if (reason.empty()) return true;
  if (!c.select_warp) throw InputError(c.file, "key target_warp", "estimate: " + reason);
  if (why) *why = reason + "; the target taken as given (target_warp: auto)";
  return false;
}

YAML::Node CandidateNode(const ModelScore& k, const char* rms_key) {
  YAML::Node e;
  e["parameters"] = k.parameters;
  e["rows"] = k.rows;
  e[rms_key] = std::sqrt(k.ss / static_cast<double>(k.rows));
  e["bic"] = k.bic;
  return e;
}

YAML::Node WarpNotApplicableNode(const std::string& why) {
  YAML::Node n;
  n["chosen"] = "flat";
  n["reason"] = why;
  return n;
}

bool IsStaticProblemConfig(const std::string& config_path) {
  const std::string f = PeekFormat(config_path);
  return f == kCameraOnlyFormat || f == kHandEyeFormat;
}

StaticConfig LoadStaticConfig(const std::string& path) {
  StaticConfig c;
  c.file = path;
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format == kCameraOnlyFormat) {
    c.kind = StaticKind::kCameraOnly;
  } else if (format == kHandEyeFormat) {
    c.kind = StaticKind::kHandEye;
    const std::string intr = root.GetEnum("intrinsics", {"estimate", "fixed", "dataset"}, "estimate");
    c.estimate_intrinsics = intr != "fixed";
    c.intrinsics_from_dataset = intr == "dataset";
    c.robot_poses_estimated = root.GetEnum("robot_poses", {"exact", "estimated"}, "exact") == "estimated";
    if (auto rn = root.GetOptionalMap("robot_noise")) {
      for (const char* k : {"rotation_rad", "position_m"}) {
        if (!rn->Has(k)) {
          rn->Ignore(k);
          continue;
        }
        const double v = rn->GetDouble(k);
        if (!(v > 0)) rn->Fail(k, std::string("must be > 0 (") + (k[0] == 'r' ? "rad)" : "m)"));
        (k[0] == 'r' ? c.robot_rotation_rad : c.robot_position_m) = v;
      }
      c.estimate_robot_noise = rn->GetBool("estimate_from_residuals", c.estimate_robot_noise);
      c.max_variance_iterations = rn->GetInt("max_iterations", c.max_variance_iterations);
      if (c.max_variance_iterations < 1) rn->Fail("max_iterations", "must be >= 1");
    }
  } else {
    root.Fail("format", "expected '" + std::string(kCameraOnlyFormat) + "' or '" + kHandEyeFormat + "', got '" +
                            format + "'");
  }
  // fixed_intrinsics: auto (or absent): the data choose k3 (equidistant: k4); a list: exactly those held.
  const YAML::Node fi = root.Raw("fixed_intrinsics");
  if (fi && fi.IsScalar()) {
    if (fi.as<std::string>() != "auto")
      root.Fail("fixed_intrinsics", "must be 'auto' or a list of intrinsic names (fx fy cx cy k1 k2 p1 p2 k3 k4)");
    c.select_lens = true;
  } else if (fi && fi.IsSequence()) {
    c.fixed_intrinsics = ReadFixedIntrinsics(root);
    c.select_lens = false;
  } else if (fi && !fi.IsNull()) {
    root.Fail("fixed_intrinsics", "must be 'auto' or a list of intrinsic names (fx fy cx cy k1 k2 p1 p2 k3 k4)");
  }
  c.outliers = ReadOutlierOptions(root, c.outliers);
  if (root.Has("target_warp")) {
    const std::string w = root.GetEnum("target_warp", {"auto", "estimate", "none"}, "none");
    c.estimate_warp = w != "none";
    c.select_warp = w == "auto";
  } else {
    root.Ignore("target_warp");
  }
  if (root.Has("target_points")) {
    const std::string w = root.GetEnum("target_points", {"auto", "estimate", "none"}, "none");
    c.estimate_points = w != "none";
    c.select_points = w == "auto";
    if (c.estimate_points && c.kind != StaticKind::kCameraOnly)
      root.Fail("target_points", "refined target points are a camera_only option (hand_eye: none)");
  } else {
    root.Ignore("target_points");
  }
  if (auto nm = root.GetOptionalMap("nominal")) {
    if (nm->Has("camera.intrinsics")) c.nominal_intrinsics = nm->GetVector("camera.intrinsics", 9);
    else nm->Ignore("camera.intrinsics");
    if (c.nominal_intrinsics)
      for (int i = 0; i < 2; ++i)
        if (!((*c.nominal_intrinsics)[i] > 0)) nm->Fail("camera.intrinsics", "fx and fy must be > 0 (px)");
  }
  if (c.kind == StaticKind::kHandEye && !c.estimate_intrinsics && !c.nominal_intrinsics)
    root.Fail("intrinsics", "'fixed' needs nominal.camera.intrinsics (9 values: fx fy cx cy k1 k2 p1 p2 k3)");
  c.loss = ReadLoss(root, "loss", c.loss);
  if (auto n = root.GetOptionalMap("noise")) {
    if (n->Has("corner_px")) {
      c.corner_px = n->GetDouble("corner_px");
      if (!(*c.corner_px > 0)) n->Fail("corner_px", "must be > 0 (px)");
    } else {
      n->Ignore("corner_px");
    }
    c.estimate_noise = n->GetBool("estimate_from_residuals", c.estimate_noise);
  }
  if (auto i = root.GetOptionalMap("init")) {
    c.init_max_images = i->GetInt("max_images", c.init_max_images);
    if (c.init_max_images < 3) i->Fail("max_images", "must be >= 3");
  }
  if (auto s = root.GetOptionalMap("solver")) {
    ReadSolverKeys(*s, &c);
  }
  if (auto cv = root.GetOptionalMap("covariance")) {
    TimeCorrelationOptions& tc = c.time_correlation;
    tc.enabled = cv->GetBool("time_correlation", tc.enabled);
    tc.block_s = cv->GetDouble("correlation_block", tc.block_s);
    if (!(tc.block_s >= 1e-3 && tc.block_s <= 1e6)) cv->Fail("correlation_block", "must be in [0.001, 1e6] s");
    tc.lags = cv->GetInt("correlation_lags", tc.lags);
    if (tc.lags < 0 || tc.lags > 1000) cv->Fail("correlation_lags", "must be in [0, 1000] blocks");
  }
  if (auto pu = root.GetOptionalMap("projection_uncertainty")) {
    if (!pu->GetBool("enabled", true)) {
      c.projection_uncertainty.reset();
      pu->Ignore("range");
      pu->Ignore("grid");
    } else {
      ProjectionUncertaintyOptions o;
      if (pu->Has("range")) {
        const std::string rs = pu->GetString("range");
        if (rs == "inf" || rs == "infinity" || rs == ".inf") {
          o.range_m = std::numeric_limits<double>::infinity();
        } else {
          char* end = nullptr;
          o.range_m = std::strtod(rs.c_str(), &end);
          if (end == rs.c_str() || *end != 0 || !(o.range_m > 0) || !std::isfinite(o.range_m))
            pu->Fail("range", "must be a distance > 0 (m) or 'infinity', got '" + rs + "'");
        }
      }
      if (pu->Has("grid")) {
        const Eigen::VectorXd gr = pu->GetVector("grid", 2);
        if (gr[0] < 2 || gr[1] < 2 || gr[0] != std::floor(gr[0]) || gr[1] != std::floor(gr[1]) || gr[0] > 1000 ||
            gr[1] > 1000)
          pu->Fail("grid", "must be two integers in [2, 1000]: [columns, rows]");
        o.grid_width = static_cast<int>(gr[0]);
        o.grid_height = static_cast<int>(gr[1]);
      }
      c.projection_uncertainty = o;
    }
  }
  root.Finish();
  return c;
}

// hand_eye `intrinsics: dataset`: the dataset's published intrinsics held when it has them (and the
// configuration gives none of its own), estimated otherwise.
static StaticConfig ResolveDatasetIntrinsics(const Dataset& d, StaticConfig c) {
  if (!c.intrinsics_from_dataset) return c;
  if (c.nominal_intrinsics) {
    c.estimate_intrinsics = false;  // the configuration's own nominal values win
    c.intrinsics_source = "held at the configuration's nominal.camera.intrinsics";
  } else if (d.camera.nominal_intrinsics) {
    c.nominal_intrinsics = Eigen::VectorXd(d.camera.nominal_intrinsics->values);
    c.estimate_intrinsics = false;
    c.intrinsics_source = "held at the dataset's camera.nominal_intrinsics (" + d.camera.nominal_intrinsics->source + ")";
    if (!c.quiet)
      std::fprintf(stderr, "hand_eye: intrinsics held at the dataset's (%s)\n",
                   d.camera.nominal_intrinsics->source.c_str());
  } else {
    c.estimate_intrinsics = true;
    c.intrinsics_source = "estimated (the dataset carries no camera.nominal_intrinsics)";
    if (!c.quiet) std::fprintf(stderr, "hand_eye: the dataset carries no intrinsics: estimated\n");
  }
  return c;
}

Result SolveStatic(const Dataset& d, const StaticConfig& c_in, std::string* residuals_csv,
                   CameraOnlySolution* solution) {
  if (!d.more_cameras.empty())
    throw InputError(d.problem_file, "key more_cameras",
                     "SolveStatic takes one camera (several cameras are the rig solve, camera_rig.h); this "
                     "dataset has " + std::to_string(d.camera_count()));
  StaticConfig c = ResolveDatasetIntrinsics(d, c_in);
  c.rig = HandEyeRigOf(d.rig);
  const double t0 = WallSeconds();
  const std::string cfg = c.file.empty() ? std::string("static configuration") : c.file;
  const char* method = c.kind == StaticKind::kCameraOnly ? "camera_only" : "hand_eye";
  if (!d.has_camera()) throw InputError(d.problem_file, "key camera", std::string(method) + " needs camera corners");
  StaticState s;
  s.lens = LensModelFromString(d.camera.model);
  std::string no_warp;  // target_warp: auto on a target the warp does not apply to: why
  s.warped = c.estimate_warp && TargetWarpExtent(d, c, &s.extent, &no_warp);
  if (!no_warp.empty() && !c.quiet) std::fprintf(stderr, "solve: target: flat (%s)\n", no_warp.c_str());
  StaticInput in = CollectImages(d, c, method);
  CornerSets cs = AllCorners(in);
  OutlierLog log;
  log.options = c.outliers;
  for (const auto& im : in.ims) log.measurements += static_cast<long>(im.points.size());
  // The selection starts from Zhang's method with the selected entry held (OpenCV's k3 on few views is wild).
  const bool select = c.select_lens && c.estimate_intrinsics;
  const InitInfo init = Initialise(d, select ? WithEntry(c, SelectedEntry(s.lens), true) : c, cfg, in, &s);
  const double t_init = WallSeconds() - t0;
  YAML::Node lens_selection;
  StaticConfig c_final = c;
  StaticSolve o = select ? SolveSelectingLens(d, &c_final, cfg, method, &cs, &in, &s, &log, &lens_selection)
                         : SolveRejecting(d, c, cfg, method, &cs, &in, &s, &log);
  YAML::Node warp_selection;
  if (s.warped && c.select_warp)
    o = SelectWarp(d, c_final, cfg, method, &cs, &in, &s, &log, std::move(o), &warp_selection);
  if (residuals_csv) *residuals_csv = ResidualsCsv(d, c_final, s, cs, log);
  Result r = MakeResult(d, c_final, method, s, in, init, o, log, lens_selection, t0, t_init);
  if (!no_warp.empty()) warp_selection = WarpNotApplicableNode(no_warp);
  if (warp_selection) r.extra["warp_selection"] = warp_selection;
  if (solution) {
    solution->lens = s.lens;
    const int n_intr = s.lens == LensModel::kEquidistant ? 8 : 9;
    for (int k = 0; k < 9; ++k) {
      solution->intrinsics[k] = s.intr[k];
      solution->held[k] = !c_final.estimate_intrinsics || k >= n_intr || Has(c_final.fixed_intrinsics, IntrinsicName(s.lens, k));
    }
    solution->corner_px = o.sigma_used;
    solution->warped = s.warped;
    solution->warp[0] = s.warp[0];
    solution->warp[1] = s.warp[1];
    solution->X = GetPose(s.q_tc, s.p_tc);
    solution->Z = GetPose(s.q_bg, s.p_bg);
    solution->robot_rotation_rad = o.sigma_rot;
    solution->robot_position_m = o.sigma_pos;
    solution->images.clear();
    for (size_t i = 0; i < cs.full.ims.size(); ++i) {  // the images in use (cs.full and `in` parallel)
      CameraOnlyImage im;
      im.stamp_ns = d.images[cs.full.ims[i].index].stamp_ns;
      im.T_cam_target = CameraTarget(c_final, s, cs.full, i);
      if (c_final.kind == StaticKind::kHandEye) im.T_base_tool = cs.full.stations[i];
      im.ids = cs.full.ims[i].ids;
      im.points = cs.full.ims[i].points;
      im.uv = cs.full.ims[i].uv;
      im.outlier = cs.outlier[i];
      solution->images.push_back(std::move(im));
    }
  }
  return r;
}

}  // namespace rigcal
